# Conda environment for `snakemake --sdm conda`; the pip install (README) is the main path.
name: chitah
channels:
  - conda-forge
dependencies:
  - python=3.11
  - numpy>=2.0
  - scipy>=1.13
  - astropy>=7.0
  - photutils>=3.0
  - reproject>=0.20
  - h5py>=3.10
  - matplotlib>=3.8
  - pip
  - pip:
      - -e ../
