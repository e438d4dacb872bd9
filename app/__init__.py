"""HRC Explorer, the Streamlit app. ``app/main.py`` is the router; ``app/screens`` holds the pages and
``app/views`` the small, UI-free (or nearly) building blocks the pages share. The app drives the engine
only through its public API and renders event dicts, so live and recorded runs look the same."""
