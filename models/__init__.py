"""The hand models (URDF + YAML + meshes), installed as package data ``drake_grasp._models``."""
