"""Viewers: matplotlib figures (plots), a GIF animation (animation) and meshcat (meshcat_view).

Each module imports its heavy library only when called, so planning never loads them.
"""
