"""Visual logging (rerun), the colour map and the docs' renderer.

Nothing is imported here but the colour modes, so that the CLI can name them without loading Warp."""

COLOR_MODES = ("phase_temperature", "temperature", "phase")  # viz/colors.py: particle_colors
