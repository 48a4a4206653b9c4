"""HTTP API: the FastAPI app factory, its routers under /api/v1, auth and error handling."""
