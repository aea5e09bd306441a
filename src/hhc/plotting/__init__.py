"""Figures. The only package of hhc that imports matplotlib."""
