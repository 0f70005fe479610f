"""003: sliding-mode trajectory tracking (spray painting): SAA, PCA, RRS and the controller."""
