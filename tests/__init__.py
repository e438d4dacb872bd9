"""The test suite (a package, so that ``tests.<helper>`` is this folder even where an installed
distribution ships a top-level ``tests`` package of its own)."""
