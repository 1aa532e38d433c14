# Controller node parameters (gains_file defaults to iwm_core's tuned config/gains.yaml)
/**:  # any node name and namespace: give this file to that one node
  ros__parameters:
    controller: hybrid       # passive, skyhook, groundhook, hybrid, clipped-optimal
    model: dva
    params_file: ""
    speed_kmh: 60.0
    radial_force: true
    rt_priority: 50          # SCHED_FIFO priority when the system allows; 0 = normal scheduling
    cpu: -1                  # CPU to pin to; -1 = any
