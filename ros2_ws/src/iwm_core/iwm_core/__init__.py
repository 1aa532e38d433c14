"""Pure IWM-suspension science: SRM radial force, 3-DOF/5-DOF models, ISO 8608 roads, fixed-step
integrator, metrics, control laws and optimisers. Imports no rclpy.
"""
