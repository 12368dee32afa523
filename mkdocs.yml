# The documentation site: `make docs` builds it into site/ with warnings as errors (broken links
# and references fail), as tests/test_docs.py does on every `make test`. Pages under tasks/,
# training/recipes.md, training/pretrained.md and reference/ are generated from the code by
# docs/generate.py.
site_name: mjland
site_description: MuJoCo tasks for autonomous landing and interception, with a TorchRL training stack
repo_name: mjland
docs_dir: docs
strict: true
exclude_docs: |
  generate.py
theme:
  name: material
  font: false  # the system's fonts: the site loads nothing from outside
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy
  palette:
    primary: indigo
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          # The source tree's tasks/ and train/ are installed as mjland.tasks and mjland.train
          # (package-dir); griffe reads them from the tree, as top-level tasks and train.
          paths: ["."]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: false
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tasks:
      - tasks/index.md
      - ship_landing: tasks/ship_landing.md
      - rocket: tasks/rocket.md
      - intercept: tasks/intercept.md
      - Models and sources: domains.md
      - Fidelity for sim-to-real: fidelity.md
  - Training:
      - training/index.md
      - Recipes: training/recipes.md
      - Shipped policies: training/pretrained.md
      - Export: training/export.md
  - Evaluation:
      - evaluation.md
      - The papers' numbers: papers.md
  - Architecture: architecture.md
  - Reliability: reliability.md
  - Benchmarks: benchmarks.md
  - Gallery: gallery.md
  - Formulas and sources: sources.md
  - API reference:
      - reference/mjland.md
      - reference/mjland.tasks.md
      - reference/mjland.tasks.declarations.md
      - reference/mjland.tasks.base.md
      - reference/mjland.tasks.options.md
      - reference/mjland.tasks.dynamics.md
      - reference/mjland.tasks.sensing.md
      - reference/mjland.tasks.shaping.md
      - reference/mjland.envs.worlds.md
      - reference/mjland.envs.batch.md
      - reference/mjland.envs.gymnasium_env.md
      - reference/mjland.envs.torchrl_env.md
      - reference/mjland.policies.md
      - reference/mjland.policies.networks.md
      - reference/mjland.policies.checkpoints.md
      - reference/mjland.policies.export.md
      - reference/mjland.evaluation.protocol.md
      - reference/mjland.evaluation.suite.md
      - reference/mjland.train.config.md
      - reference/mjland.train.run.md
      - reference/mjland.train.release.md
      - reference/mjland.render.md
      - reference/mjland.sim.waves.md
      - reference/mjland.sim.wind.md
      - reference/mjland.sim.airwake.md
