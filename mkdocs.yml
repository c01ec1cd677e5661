site_name: hoi-assist-env
site_description: A MuJoCo benchmark for anticipatory robotic assistance
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Getting started: index.md
  - The environments: environment.md
  - Agents (reinforcement learning): agents.md
  - The scripted human and the scenarios: scenarios.md
  - Predictors:
      - The interface and the baselines: predictors.md
      - The GWR chain predictor: gwr.md
      - The 2G-GCN predictor: gcn.md
  - Benchmarks: benchmarks.md
  - Results: results.md
  - The robot: robot.md
  - The papers: papers.md
  - The world: world.md
  - Guarantees: guarantees.md
  - Status: status.md
  - API reference: api.md
  - Changelog: changelog.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            heading_level: 2
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
validation:
  links:
    not_found: warn
    anchors: warn
