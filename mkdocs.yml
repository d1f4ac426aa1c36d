site_name: taichi_particles
site_description: A particle-system simulator on Taichi, after Witkin & Baraff, for students, artists and engineers.
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

exclude_docs: |
  hooks/
  experiments/

hooks:
  - docs/hooks/scene_reference.py

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.details

plugins:
  - search
  - mkdocs-jupyter:
      execute: false            # tests/test_notebooks.py executes them
      include: ["*.ipynb"]
      cache: false              # (its cache would be written to .cache/ in the working directory)
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            heading_level: 3
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: false
            separate_signature: false
            show_if_no_docstring: false

validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn

nav:
  - Home: index.md
  - Guide:
      - Using it from Python: guide/python.md
      - Scene files: guide/scene-files.md
      - Cloth, ropes and soft bodies: guide/cloth.md
      - Emitters and effects: guide/emitters.md
      - Rendering, camera and looks: guide/rendering.md
      - Plots and exports: guide/plots-exports.md
      - Sweeps and batched worlds: guide/sweeps-batched.md
      - Tuning: guide/tuning.md
      - Spatial forces: guide/spatial-forces.md
      - Flocks and crowds: guide/flocks.md
      - Fluids: guide/fluids.md
      - Demos: guide/demos.md
      - Command line: guide/command-line.md
      - The classroom checker: guide/classroom.md
  - Notebooks:
      - The first 30 minutes: notebooks/first_30_minutes.ipynb
  - Assignments:
      - Overview: assignments/README.md
      - A stiffening spring chain: assignments/force/force.ipynb
      - The leapfrog integrator: assignments/integrator/integrator.ipynb
      - A cloth that does not sag: assignments/cloth/cloth.ipynb
      - A planet's gravity: assignments/planet/planet.ipynb
  - Gallery: gallery.md
  - Reference:
      - Scene files: reference/scene.md
      - Python API: reference/api.md
  - Architecture: architecture.md
  - Extending: extending.md
  - Benchmarks:
      - Overview: bench/index.md
      - Core throughput: bench/core.md
      - Cloth against Warp: bench/cloth.md
      - Implicit Euler: bench/implicit.md
      - Emitters: bench/emitters.md
      - Rendering: bench/render.md
      - Memory: bench/memory.md
      - Accuracy: bench/accuracy.md
      - Stability: bench/stability.md
      - Sweeps: bench/sweep.md
      - Tuning: bench/tune.md
      - Molecular dynamics: bench/md.md
      - N-body: bench/nbody.md
      - Barnes–Hut: bench/barnes_hut.md
      - Flocks: bench/flock.md
      - Water: bench/water.md
      - The build stage: bench/build_stage.md
      - Measurement notes: bench/notes.md
  - Tests: testing.md
