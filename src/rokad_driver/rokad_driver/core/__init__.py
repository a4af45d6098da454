"""ROS-free core of rokad_driver: protocol, safety state machines, impedance law, device model."""
