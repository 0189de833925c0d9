# The jobs' environment for `snakemake --sdm conda` (the pip install of the README is the
# main path).  Exact versions: those the test suite and the demo ran with (pip freeze of
# the project's venv, Python 3.11.7, 2026-12-17), the whole set of chitah's run-time
# dependencies and theirs, so that the environment is the same wherever it is created.
# chitah itself is not installed here: every workflow script puts its own repository on
# sys.path first (workflow/scripts/*.py), so the jobs run the chitah of the clone that
# runs the workflow, editable install or not (a relative `pip: -e ../` cannot work: conda
# resolves it inside .snakemake/conda/).  Snakemake is not needed in it either: it adds
# its own module to the scripts' path.
#
# Checked in the tests (tests/test_envs.py): every entry pinned, no path or URL, every
# dependency of pyproject.toml present at a version it allows, and every pinned package's
# own requirements pinned too.  Creating it with conda cannot be tested on this project's
# machines (no conda channel is reachable from them); the pip part was installed into a
# fresh Python 3.11.7 venv from this list (`pip install --no-deps`, then `pip check`).
# After changing pyproject.toml's dependencies, update the pins from a working venv.
name: chitah
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11.7
  - pip=23.2.1
  - pip:
      # chitah's dependencies (pyproject.toml)
      - numpy==2.4.6
      - scipy==1.17.1
      - astropy==8.0.3
      - photutils==3.0.0
      - reproject==0.21.0
      - h5py==3.16.0
      - matplotlib==3.11.2
      - PyYAML==6.0.5
      # theirs
      - astropy-iers-data==0.2026.12.14.0.39.43
      - astropy_healpix==2.0.1
      - click==8.5.1
      - cloudpickle==3.1.3
      - contourpy==1.3.3
      - cycler==0.12.1
      - dask==2026.11.0
      - dask-image==2026.5.0
      - donfig==0.8.1.post1
      - fonttools==4.69.1
      - fsspec==2026.9.0
      - google-crc32c==1.9.1
      - ImageIO==2.38.2
      - importlib_metadata==10.2.0
      - kiwisolver==1.5.1
      - lazy-importer==0.1.0
      - locket==1.0.0
      - numcodecs==0.16.6
      - packaging==25.0
      - partd==1.4.2
      - pillow==13.0.0
      - PIMS==0.7
      - PyAVM==0.9.9
      - pyerfa==2.0.1.5
      - pyparsing==3.3.3
      - python-dateutil==4.0.0
      - slicerator==1.1.0
      - tifffile==2026.3.3
      - toolz==1.2.0
      - typing_extensions==4.16.0
      - tzdata==2026.6
      - zarr==3.1.6
      - zipp==4.1.2
