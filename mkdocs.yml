site_name: kinflow
site_description: Grasp synthesis for any gripper, JAX-native
docs_dir: docs
site_dir: site
copyright: Apache-2.0

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

plugins:
  - search

# index.md (the README) and cli.md (from the CLI's command tree) are made by the hooks at build time;
# a nav entry whose page does not exist fails `mkdocs build --strict` (validation.nav below).
hooks:
  - docs/hooks/kinflow_docs.py

exclude_docs: |
  hooks/

validation:
  nav:
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

nav:
  - Quickstart: index.md
  - Concepts:
      - Architecture: architecture.md
      - Gripper spec (adding a gripper): adding-a-gripper.md
      - Scenes and point clouds: scenes.md
      - Evaluation protocols: evaluation.md
      - Dataset format: dataset.md
      - Model and flow: model.md
      - Viewer: viewer.md
  - CLI reference: cli.md
  - Training: training.md
  - Benchmarks: benchmarks.md
  - Results: results.md
  - Docs and releases: releasing.md
