"""Performance benchmarks of the engine and the CLI; run them all with `make bench`."""
