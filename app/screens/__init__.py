"""The app's pages; each module has ``render()`` that st.navigation calls."""
