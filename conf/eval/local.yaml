# Serial, in-process evaluation.
kind: local
timeout_s: 60.0
