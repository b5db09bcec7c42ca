"""rclpy helpers shared by the nodes: QoS from parameters, ranged parameters, stamps, main."""
