"""Data stage: the dataset format, the simulator, cup geometry, MATLAB import."""
