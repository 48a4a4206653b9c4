"""PDF inspection reports."""
