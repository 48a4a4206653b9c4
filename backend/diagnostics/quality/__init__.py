"""Data-quality checks of a stand recording: channels, mains hum, delay, plausibility."""
