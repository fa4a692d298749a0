"""The 2D section model (``model``: plane stress/strain finite elements of the x-z section, every
layer meshed through its thickness) and its exact oracle (``exact``: the simply supported layered
strip, Navier forms in x and a transfer matrix through the thickness). docs/plane2d.md."""
