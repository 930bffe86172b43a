site_name: bemap
site_description: Balanced energy minimization disk maps of triangle meshes and their face applications
repo_name: bemap
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Install: install.md
  - Getting started: guide.md
  - Command line: cli.md
  - Meshes as tools export them: meshes.md
  - File formats: formats.md
  - The algorithm: algorithm.md
  - Applications:
      - Holes and remeshing: applications/remeshing.md
      - Landmark registration: applications/registration.md
      - Morphing: applications/morphing.md
      - Chinese virtual broadcasting: applications/broadcasting.md
      - Head-face fusion: applications/fusion.md
      - Many meshes (batch): applications/batch.md
      - Inside Blender: applications/blender.md
  - Accuracy: accuracy.md
  - Benchmarks: benchmarks.md
  - Design notes: design.md
  - API reference: api.md
hooks:
  - tools/docs_hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
            filters: ["!^_"]
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
