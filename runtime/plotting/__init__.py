"""Figures (matplotlib). Importing these modules never changes the matplotlib backend; only the
command line selects a non-interactive one.
"""
