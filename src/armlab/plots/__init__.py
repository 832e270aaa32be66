"""Figures of armlab (matplotlib, headless).

Submodules import matplotlib only inside their drawing functions, so importing
``armlab`` or ``armlab.plots`` never imports matplotlib.
"""
