"""Bundled plant simulator with the paper's uncertain dynamics."""
