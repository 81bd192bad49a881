# Conda environment for the RadDQN replication suite (CPU only).
#
#   conda env create -f envs/raddqn.yaml      # or: mamba env create -f envs/raddqn.yaml
#   conda activate raddqn
#
# Mirrors pyproject.toml's dependencies (and its `test` extra). Keep the two in step.
# PyTorch is pinned to the CPU build of 2.13.0, as constraints.txt pins it for pip.
# Snakemake is published on bioconda, which must come after conda-forge.
# The pip section installs the package itself in editable mode; pip runs from this file's
# folder, so ".." is the repository root.
name: raddqn
channels:
  - conda-forge
  - bioconda
dependencies:
  - python=3.11
  - pip
  - pytorch=2.13.0=cpu_*
  - gymnasium>=1.0
  - networkx>=3.2
  - snakemake>=8.0
  - pandas>=2.0
  - seaborn>=0.13
  - matplotlib>=3.8
  - numpy>=1.26
  - scipy>=1.11
  - pyyaml>=6.0
  - tqdm>=4.66
  - pillow>=10
  - stable-baselines3>=2.3
  - pytest>=8
  - ruff>=0.5
  - pip:
      - frechetdist==0.6
      - sb3-contrib>=2.3
      - rliable>=1.2
      - -e ..
