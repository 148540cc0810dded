"""cranecat.sandbox: a private network namespace (cranecat.netns) with a veth pair and the emulated segment
in its own process, so the real master can run against it (demo, tests, benchmarks)."""
