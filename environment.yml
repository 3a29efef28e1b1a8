# Conda environment with the same pinned packages as pyproject.toml
# (tests/test_environment.py keeps the two in agreement).
# System libraries: open3d needs libusb-1.0; headless rendering needs Mesa EGL + DRI
# (Debian: libusb-1.0-0 libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1).
name: roadside
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - numpy==2.4.6
      - scipy==1.17.1
      - pyyaml==6.0.4
      - tqdm==4.70.1
      - matplotlib==3.11.2
      - pillow==13.0.0
      - isal==1.9.1
      - opencv-python==5.1.0.95
      - imageio==2.38.2
      - trimesh==5.2.5
      - pyrender==0.1.45
      - PyOpenGL==3.1.0
      - open3d==0.20.0
      - eclipse-sumo==1.28.0
      - libsumo==1.28.0
      - sumolib==1.28.0
      - torch==2.15.0
      - torchvision==0.29.2
      - ultralytics==8.4.190
      - onnx==1.23.2
      - onnxruntime==1.32.0
      - papermill==2.7.0
      - nbformat==5.11.1
      - ipykernel==7.4.0
      - jupyterlab==4.6.7
      - trackeval==1.3.0
      - tabulate==0.10.0
      - ray==2.60.0
      - pyarrow==23.0.1
      - pytest==9.2.0
      - pytest-xdist==3.9.0
      - shapely==2.2.0
      - pycocotools==2.0.11
      - ruff==0.17.7
      - -e .
