"""Placeholder page."""
import streamlit as st


def render() -> None:
    st.markdown("## compare")
