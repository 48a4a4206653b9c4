"""The stand-PC agent: converts a stand's own exports and forwards them to the service."""
