"""Figures and reports. Matplotlib runs headless (Agg); every function writes PNG files."""
