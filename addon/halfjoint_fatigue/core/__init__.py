"""Blender-free core of the add-on: name mapping, anthropometry, strength actions, reports.

Nothing in this package imports ``bpy``; it is tested with plain pytest as well.
"""
