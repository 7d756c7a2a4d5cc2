# benchmarks are added per issue
