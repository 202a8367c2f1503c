"""Helpers shared by the test tiers (importable as ``support.*``: pyproject puts tests/ on the
path). Nothing here is a test; test modules import from here, never from each other."""
