"""Recorded runs: rosbag2 bags (MCAP) read back (``read``), written crash-safe (``write``),
their timing (``timing``), recovered after a crash (``recovery``), and the QoS profiles of
their channels (``qos``). No rclpy: bags are analysed on machines without ROS."""
