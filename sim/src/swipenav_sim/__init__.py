"""swipenav simulation tools."""
