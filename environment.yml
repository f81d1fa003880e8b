# For conda users. Mirrors pyproject.toml's dependencies (the single source) in a pip section.
name: rgsc
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - torch==2.13.0
      - -e .[dev,ray]
