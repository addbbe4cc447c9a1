"""chain_drive: the ROS 2 shell around chain_model_py (messages, timers,
parameters, QoS, diagnostics); the physics lives in chain_model_py."""
