# The documentation site: the guides in docs/ and an API reference built from the docstrings.
# CI builds it with warnings as errors (tests/test_docs.py runs `mkdocs build --strict`).
site_name: equipoise
site_description: Multibody dynamics of a body carrying equipment
docs_dir: docs
site_dir: build/site
theme:
  name: material
  features: [navigation.sections, content.code.copy]
markdown_extensions:
  - tables
  - admonition
  - toc: {permalink: true}
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            extensions: [docs/rst_roles.py:RstRoles]
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            heading_level: 2
nav:
  - Home: index.md
  - API reference:
      - Overview: api/index.md
      - simulate: api/simulate.md
      - cosimulate: api/cosimulate.md
      - FMI (export_fmu, FmuEquipment): api/fmi.md
      - drive (driven solves): api/drive.md
      - predict: api/predict.md
      - Prediction problem files: api/problem-files.md
      - simulate_batch, cosimulate_batch: api/batch.md
      - load_run and run folders: api/load_run.md
      - Errors: api/errors.md
  - Guides:
      - Architecture: architecture.md
      - Scenario files: scenario-files.md
      - Human bodies: humans.md
      - Inputs over time: inputs.md
      - Results and file formats: results.md
      - Co-simulation: cosimulation.md
      - "FMI: FMUs both ways": fmi.md
      - Driven solves: driven-solves.md
      - Prediction: prediction.md
      - Human tasks with equipment: human-tasks.md
      - "Design: sensitivities, co-design, fronts": design.md
      - Motion capture: mocap.md
      - OpenSim models: opensim.md
      - Sweeps: sweeps.md
      - Performance: performance.md
      - Thesis equations: thesis-equations.md
      - "Validation: kernel": validation-kernel.md
      - "Validation: MuJoCo": validation-mujoco.md
