# The documentation site: make docs (python -m mkdocs build --strict), written to site/.
site_name: hopper_sim
site_description: DEM of granular discharge from a quasi-2D hopper, reproducing Cheng (2012)
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features: [navigation.sections, navigation.top, content.code.copy, toc.follow]
exclude_docs: |
  hooks/
  reference/*/report.md
hooks:
  - docs/hooks/generated.py
markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
nav:
  - Home: index.md
  - The model:
      - Scene, laws and rules: model.md
      - Plate friction: model/plate-friction.md
  - Workflow: workflow.md
  - Configuration: configuration.md
  - Outputs: outputs.md
  - Analyses:
      - Beverloo, survival, flow laws, jamming: analyses.md
      - Sequential calibration: calibration.md
  - Findings: findings.md
  - Reference results: reference.md
  - Arches and photoelastic pictures: arches.md
  - Performance: performance.md
  - CLI: cli.md
  - API reference: api.md
  - Changelog: changelog.md
# Strict fails on a page outside the nav, a broken link or a link to a missing anchor.
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
