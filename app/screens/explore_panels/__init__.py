"""Panels of the Explore page that live in modules of their own (the page keeps the run controls)."""
