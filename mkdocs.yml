# The documentation site: `python3 -m pip install '.[docs]' && python3 -m mkdocs serve`
# (`.ci/run` builds it with --strict into a temporary directory; site/ is never committed).
site_name: aam-verify
site_description: >-
  Verify air-traffic conflict-resolution rules for Advanced Air Mobility on a lattice airspace:
  exhaustive exploration, Z3 proofs, MIP optimality oracle
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

# Broken links and anchors fail the strict build, and so does a page of docs/ left out of the
# nav (omitted_files): a new page gets a nav entry here and a link in the README's Documentation
# list (tests/test_docs.py checks that every nav page is linked from the README).
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences

plugins:
  - search
  # examples/tour.ipynb (docs/tour.ipynb is a link to it), rendered as a page: its code and
  # text; not executed at build time (tests/test_notebook.py executes it).
  - mkdocs-jupyter:
      include: ["tour.ipynb"]
      execute: false
      cache: false  # (its cache would be written into the checkout, .cache/)
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            members_order: source
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 3
            filters: ["!^_"]

nav:
  - Home: index.md
  - Getting started:
      - Installation: installation.md
      - Commands: commands.md
      - Exit status and errors: errors.md
      - Hardening (bounds, hostile input): hardening.md
      - Formats: formats.md
      - Campaigns at scale: campaigns.md
      - The testing kit: testing-kit.md
      - Your own resolver (plug-ins): plugins.md
  - Results:
      - Findings: findings.md
      - Resolver comparison (report): report/index.md
      - Probabilities under random delays: probability.md
      - Airspace scale (density): scale.md
      - Rule design (default space): design-default/index.md
      - Rule design (delay robustness): design-robustness/index.md
      - Rule design (holds): design-holds/index.md
  - The model:
      - Specification: SPEC.md
      - Model decisions: model-decisions.md
  - Engines and proofs:
      - Explicit-state explorer: explorer.md
      - Compiled kernel: kernel.md
      - Statistical model checking: smc.md
      - Z3 proofs: proofs.md
      - SPIN: spin.md
      - Rule design: design.md
      - Counterexamples and the viewer: viewer.md
  - Disturbances and margins:
      - Robustness (delays, non-compliance): robustness.md
      - Mixed equipage and lost messages: mixed.md
      - Exact probabilities under random delays: probability.md
      - Continuous margins and BlueSky: margins.md
  - Development:
      - Layout and architecture: layout.md
      - Python API: api.md
      - Notebook tour (examples/tour.ipynb): tour.ipynb
