"""Fitting OpenGL light and material constants to target images, and exporting them."""

__version__ = "0.1.0"
