"""The pure core: vehicle parameters, frames, reference samples, validation, metrics,
thruster geometry and allocation. numpy and the standard library only, importable without
rclpy (test/test_layering.py checks it)."""
