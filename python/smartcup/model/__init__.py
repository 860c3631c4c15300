"""Model stage: eq. 1, the float MLP, training, model files, ONNX, evaluation, calibration."""
