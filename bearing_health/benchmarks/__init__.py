"""Benchmarks: one module per topic, each with NAME, HELP and run(args) printing figures."""
