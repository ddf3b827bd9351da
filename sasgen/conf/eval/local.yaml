# Serial, in-process evaluation.
kind: local
timeout_s: 60.0
# process: scenarios run in one child process, so a scenario that crashes the simulator
# (segfault) is a counted failure and the run goes on; none: in the run's own process
isolation: process
