"""Host harness: serial protocol client, emulated-board launchers, on-device checks."""
