"""Shared data of the finger-population tests."""
import numpy as np

#: Two designs feasible (and certified) on every finger of the default population (a certified GA and
#: BB-BC run on it, experiment 2, seed 1, rounded to 0.001 mm).
ROBUST = np.array([[38.032, 10.072, 22.368, 47.25, 30.222, 79.243, 23.834, 16.89, 30.369],
                   [38.085, 10.0, 15.054, 50.948, 39.814, 84.616, 28.658, 16.896, 39.745]])

#: The default population's smallest and largest finger, as a population file.
EXTREMES = """
[population]
name = "extremes"
[[finger]]
name = "small"
Lp = 34.4
Lm = 21.6
[[finger]]
name = "large"
Lp = 45.8
Lm = 28.8
"""
