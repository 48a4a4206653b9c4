"""The service layer: what the API routes, the CLI and the jobs call (routes stay thin)."""
