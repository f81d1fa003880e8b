# For conda users. Mirrors pyproject.toml (the single source of dependencies) in a pip
# section; tests/test_repo.py checks that the two agree. Then: pip install -e . --no-deps
name: rgsc
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - "numpy>=1.26"
      - "gymnasium>=1.0,<2"
      - "pymunk>=6.6,<8"
      - "torch==2.13.0"
      - "pandas>=2.1"
      - "matplotlib>=3.8"
      - "pillow>=10.1"
      - "seaborn>=0.13"
      - "scipy>=1.11"
      - "tqdm>=4.66"
      - "mistune>=3.0"
      - "jinja2>=3.1"
      - "papermill>=2.5"
      - "nbconvert>=7.10"
      - "ipykernel>=6.25"
      - "jupyterlab>=4.0"
      - "jupytext>=1.16"
      - "ipywidgets>=8.0"
      - "ninja>=1.11"
      # extra: dev
      - "pytest>=8"
      - "hypothesis>=6.90"
      - "ruff>=0.5"
      - "pytest-timeout>=2.2"
      - "selenium>=4.11"
      - "import-linter>=2.1"
      # extra: ray
      - "ray>=2.9"
      # extra: sb3
      - "stable-baselines3>=2.3"
