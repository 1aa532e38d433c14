# Plant node parameters (ros2 run iwm_plant plant_node --ros-args --params-file <this>)
iwm_plant:
  ros__parameters:
    model: dva
    params_file: ""          # flat YAML of overrides, e.g. optimize's best_params.yaml
    radial_force: true
    speed_kmh: 60.0
    dt: 0.001                # s, fixed step
    mode: realtime           # realtime (1 kHz wall timer) or lockstep (deterministic)
    duration: 30.0           # s of sim time; 0 = until stopped
    command_timeout: 0.02    # s without a command before the passive fail-safe
    semi_active: true
