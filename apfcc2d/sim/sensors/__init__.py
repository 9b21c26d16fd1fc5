"""What robots sense: perception (noise, latency, field of view), Kalman tracks, lidar.
Pure numpy, between the engine's state and the planners."""
