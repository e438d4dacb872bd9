"""The training-cost study of HRC.md §5 (placeholder exports; completed below)."""
