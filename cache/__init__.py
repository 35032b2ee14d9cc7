"""Cached solver service and parameter sweeps (depends on `solver` only)."""
