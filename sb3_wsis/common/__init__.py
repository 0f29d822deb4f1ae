"""Shared machinery: atomic file writes and small helpers used across the package."""
