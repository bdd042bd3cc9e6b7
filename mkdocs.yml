# The documentation site: `make docs` builds it into site/ (strict: any warning fails the build,
# and `make test` builds it too). The API pages under docs/reference/ are generated from the
# numpydoc docstrings of src/uavtrack by mkdocstrings; the other pages are plain Markdown.
site_name: uavtrack
site_description: Optimal tracking control and state estimation of small UAVs.
docs_dir: docs
strict: true
theme:
  name: mkdocs
  navigation_depth: 3

nav:
  - Home: index.md
  - Architecture: architecture.md
  - Conventions: conventions.md
  - Theory:
      - LQ tracker: theory/lq-tracker.md
      - Minimax tracker: theory/minimax-tracker.md
      - Baseline controllers: theory/baseline-controllers.md
      - Ultrastick 25e model: theory/ultrastick-model.md
      - Aircraft model files: theory/aircraft-models.md
      - Lateral identification: theory/identification.md
      - Attitude filters: theory/attitude-filters.md
      - Robustness campaign: theory/robustness-campaign.md
      - Nonlinear flight: theory/nonlinear-flight.md
      - Quadrotor experiments: theory/quadrotor-experiments.md
      - C export: theory/c-export.md
  - API reference:
      - Overview: reference/index.md
      - uavtrack.design: reference/design.md
      - uavtrack.linalg: reference/linalg.md
      - uavtrack.models: reference/models.md
      - uavtrack.sim: reference/sim.md
      - uavtrack.estimation: reference/estimation.md
      - uavtrack.analysis: reference/analysis.md
      - uavtrack.experiments: reference/experiments.md
      - uavtrack.reporting: reference/reporting.md
      - uavtrack.errors: reference/errors.md
      - uavtrack.conventions: reference/conventions.md

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true

hooks:
  - docs/hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            docstring_options:
              ignore_init_summary: true
              warn_unknown_params: false
              warn_missing_types: false
            docstring_section_style: table
            show_source: false
            show_if_no_docstring: false
            show_root_heading: false
            show_root_toc_entry: false
            show_submodules: false
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            members_order: source
            heading_level: 2
            filters: ["!^_"]
