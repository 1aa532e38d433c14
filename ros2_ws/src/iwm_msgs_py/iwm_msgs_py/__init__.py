"""The graph's messages (QoS profiles and mappings to standard ROS 2 types, pre-serialised
wire layouts, the latched configuration) and, in ``node/``, what every node process shares:
parameters, the spin loop, process settings, the DDS environment.
"""
