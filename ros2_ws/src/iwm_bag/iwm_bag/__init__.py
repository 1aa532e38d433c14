"""Recorded runs. The nodes: ``recorder_node`` (the graph's traffic into a rosbag2 MCAP bag),
``replay_node`` (a bag published again, like ``ros2 bag play``), ``live_view`` and
``foxglove_relay`` (Foxglove's websocket). The offline tools, which import no rclpy (bags are
analysed on machines without ROS): ``read`` (finding and iterating a bag), ``decode`` (a run and
its completeness), ``scoring``, ``write`` (crash-safe), ``timing``, ``recovery``,
``metadata_check``, ``qos``; the commands ``cli.score`` and ``cli.recover``."""
