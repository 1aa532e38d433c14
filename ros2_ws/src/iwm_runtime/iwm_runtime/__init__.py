"""What every node process of the graph shares besides its messages: parameters declared from
one table (``params``), the run loop and its signals (``spin``), SCHED_FIFO, CPU and GC
settings (``process``), throttled logs (``throttled``), light entry points (``entry``) and the
environment and DDS profile a graph starts with (``environment``)."""
