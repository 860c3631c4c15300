"""Integer (fixed-point) path: the executable specification that the C core must equal bit for bit."""
