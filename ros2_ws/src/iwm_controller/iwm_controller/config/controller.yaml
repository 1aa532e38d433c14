# Controller node parameters (gains_file defaults to iwm_core's tuned config/gains.yaml)
iwm_controller:
  ros__parameters:
    controller: hybrid       # passive, skyhook, groundhook, hybrid, clipped-optimal
    model: dva
    params_file: ""
    speed_kmh: 60.0
    radial_force: true
