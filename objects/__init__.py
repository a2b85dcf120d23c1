"""The object library (meshes, committed convex pieces, scenes.json), installed as package data
``drake_grasp._objects``."""
