"""Diagnostics: recordings in, graded and explained phase-angle results out."""
