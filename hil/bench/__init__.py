"""Speed and size benchmarks: instruction counts, cycles, sizes, host throughput, peers."""
