"""Matplotlib figures (render only: every number comes from the analysis, search or design)."""
