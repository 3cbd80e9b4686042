"""Jitted kernels. Private: they trust their inputs; the public API in ``core`` validates."""
