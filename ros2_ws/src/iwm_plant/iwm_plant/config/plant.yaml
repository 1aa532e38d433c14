# Plant node parameters (ros2 run iwm_plant plant_node --ros-args --params-file <this>)
/**:  # any node name and namespace: give this file to that one node
  ros__parameters:
    model: dva
    params_file: ""          # flat YAML of overrides, e.g. optimize's best_params.yaml
    radial_force: true
    speed_kmh: 60.0
    dt: 0.001                # s, fixed step
    mode: realtime           # realtime (deadlines t0 + k dt, steady clock) or lockstep (deterministic)
    duration: 30.0           # s of sim time; 0 = until stopped
    command_timeout: 0.02    # s without a fresh command before the passive fail-safe
    semi_active: true
    wait_controller: true    # first step only once a controller is matched
    wait_subscribers: 0      # ... and this many subscribers of the outputs (1: a recorder)
    diagnostics_period: 1.0  # s of wall time between /diagnostics reports
    timer_probe: 0.2         # share of the run a thread probes the machine's own 1 kHz timer (0: none)
    rt_priority: 50          # SCHED_FIFO priority when the system allows; 0 = normal scheduling
    cpu: -1                  # CPU to pin to; -1 = any
