"""Sensors (Sec. 2.1, 4.1): vision, magnetic scale, encoders and current sensors with noise and delay."""
