"""File formats: tiles, cutout stacks, catalogues, lens tables, atomic writers.  Nothing
here imports the method; the workflow steps that run it are in :mod:`chitah.steps`."""
