"""Example contact files for ``python -m drake_grasp.analyze``, installed as package data
``drake_grasp._examples``."""
