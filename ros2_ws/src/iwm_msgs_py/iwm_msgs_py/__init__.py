"""Topic names, QoS profiles and message mappings (standard ROS 2 messages) for the IWM graph.
"""
