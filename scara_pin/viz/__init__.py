"""Viewing runs: the Meshcat scene and its HTML export, the local viewer server, and the
notebook helper."""
