<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS settings of the IWM graph's processes (used unless FASTRTPS_DEFAULT_PROFILES_FILE
  names another file). Why: a process that dies without saying goodbye (kill -9, a crash)
  stays "matched" until its participant lease runs out, and until then every reliable writer
  keeps resending to its readers: measured here, a recorder killed with -9 took the plant's
  1 kHz loop to a real-time factor of 0.52-0.60 for the rest of a 12 s run with Fast DDS's
  default lease (20 s). With a 3 s lease announced every 0.5 s the plant drops the dead
  reader within 3 s, keeps time, and reports the lost recording (exit status 4).

  Writers announce what they hold (a heartbeat) every 0.25 s, not Fast DDS's 3 s: a reader
  repairs a sample lost on the way (a shared-memory queue that overflowed while the reader
  was starved) only when it hears one, and a 1 kHz stream keeps 1 s of history (STREAM_DEPTH):
  with 3 s the sample had left the history before it was asked for again, and the recorder
  lost thousands of messages while the plant went on. Measured (benchmarks/realtime.py, 21 s,
  alternating runs, 2026-12-16): beside 8 busy processes, 0.1 s lost nothing in 3 of 3 runs,
  3 s lost 21,183 and 27,746 messages in 2 of 3; quiet, 0 of 2 against 1 of 2 (5,054). But
  0.1 s cost 15-20 % of a core more (plant and recorder acknowledging), hence 0.25 s.

  A writer ignores a reader's repair requests for a sample during nackSupressionDuration
  after sending it (the sample is "underway"); Fast DDS's default 0 arms a timer of the
  writer's event thread for every sample to every reliable reader, and the thread woke 2,000
  times a second in the plant and the controller. An armed timer is not armed again, so
  10 ms lets one wake-up cover ten samples; a lost sample is still repaired at the next
  heartbeat, 0.25 s apart. Measured (benchmarks/realtime.py-like run, quiet, 2026-12-24
  00:20): the event threads' CPU fell from 2.0 to 0.7 % of a core (plant) and 1.8 to 0.5 %
  (controller).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="iwm_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>3</sec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="iwm_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>250000000</nanosec></heartbeatPeriod>
      <nackSupressionDuration><sec>0</sec><nanosec>10000000</nanosec></nackSupressionDuration>
    </times>
  </data_writer>
</profiles>
