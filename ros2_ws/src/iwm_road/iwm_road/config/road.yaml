# Road node parameters
/**:  # any node name and namespace: give this file to that one node
  ros__parameters:
    road: drive              # A..H, or drive (the paper's B, C, D)
    seed: 1
    speed_kmh: 60.0
    duration: 10.0           # s (per drive segment)
    dt: 0.001                # s, the plant step
    preview: 3600.0          # s published ahead of sim time: the whole road at start (it is known then)
    chunk: 0.1               # s per message
