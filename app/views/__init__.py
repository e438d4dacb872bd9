"""View building blocks: pure functions from event dicts / graphs to figures, HTML and tables."""
