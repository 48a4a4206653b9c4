"""The `shocklab` command line."""
