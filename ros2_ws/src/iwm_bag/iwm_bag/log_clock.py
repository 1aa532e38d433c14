"""A recorded message's log time, as rosbag2 records it: its reception on the wall clock, or
under ``use_sim_time`` the ROS clock at that reception: the last /clock received by then."""

from __future__ import annotations

import bisect

from iwm_msgs_py.cdr import stamp_ns

__all__ = ["LogClock"]

CLOCKS_KEPT = 1000  # /clock messages remembered for the log times under use_sim_time (10 s at 100 Hz)


class LogClock:
    """Log times from reception times.

    Parameters
    ----------
    sim_time : bool
        The recorder runs on ``use_sim_time`` (the plant's /clock).
    """

    def __init__(self, sim_time: bool) -> None:
        self.sim_time = sim_time
        self._received: list[int] = []  # of the recent /clock messages: their reception (wall ns) ...
        self._values: list[int] = []  # ... and their time (ns)

    def saw_clock(self, data: bytes, received_ns: int) -> None:
        """A /clock message, remembered for the log times of what arrives after it (the
        clock's reader is taken first in each round).

        Parameters
        ----------
        data : bytes
            The /clock message's CDR.
        received_ns : int
            Its reception (wall clock, ns).
        """
        self._received.append(received_ns)
        self._values.append(stamp_ns(data))
        if len(self._received) > 2 * CLOCKS_KEPT:
            del self._received[:CLOCKS_KEPT], self._values[:CLOCKS_KEPT]

    def log_time(self, received_ns: int) -> int:
        """A message's log time (ns; 0 before the first /clock under ``use_sim_time``, as rclpy's clock).

        Parameters
        ----------
        received_ns : int
            Its reception (wall clock, ns).

        Returns
        -------
        int
            The log time (ns).
        """
        if not self.sim_time:
            return received_ns
        at = bisect.bisect_right(self._received, received_ns)
        return self._values[at - 1] if at else 0
