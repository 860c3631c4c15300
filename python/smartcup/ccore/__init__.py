"""C-core stage: the fixed-point C core built for the host and called through ctypes."""
