# Conda environment for drinklib: the same pins as requirements.txt (tests/test_packaging.py checks).
# conda env create -f environment.yml && conda activate drinklib && pip install --no-deps -e .
name: drinklib
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - torch==2.13.0
      - numpy==2.4.6
      - scipy==1.17.1
      - pandas==3.1.2
      - openpyxl==3.1.5
      - ezc3d==1.7.2
      - plotly==7.2.0
      - kaleido==1.5.2
      - pytorch-kinematics==0.10.0
      - lxml==6.2.1
      - meshcat==0.3.2
      - airo-models==0.0.12
      - mujoco==4.2.0
      - movement-primitives==0.9.1
      - pytransform3d==3.18.0
      - scikit-learn==1.9.1
      - joblib==1.6.0
      - threadpoolctl==3.8.0
      - similaritymeasures==1.5.0
      - tqdm==4.70.1
      - matplotlib==3.11.2
      - jupyterlab==4.6.7
      - ipykernel==7.4.0
      - ipywidgets==8.1.9
      - anywidget==0.11.0
      - psygnal==0.17.0
      - jupytext==1.19.8
      - papermill==2.7.0
      - nbclient==0.11.0
      - nbformat==5.11.1
      - playwright==1.66.0
      - pytest==9.2.0
      - pytest-timeout==2.4.0
      - pytest-xdist==3.9.0
      - ruff==0.17.8
