# The documentation site: `pip install '.[docs]'`, then `mkdocs serve` (live preview) or `mkdocs build --strict`
# (what scripts/test.sh runs: a broken link, a missing snippet or an unresolved reference fails the build).
site_name: resetband
site_description: Reset controllers with quantized sensors and reset bands
copyright: Copyright &copy; 2026 the resetband developers (MIT)
strict: true
exclude_docs: |
  griffe_roles.py
  hooks/
hooks:
  - docs/hooks/offline_math.py
  - docs/hooks/tutorial_outputs.py
  - docs/hooks/study_numbers.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    primary: indigo

nav:
  - Getting started: index.md
  - Concepts: concepts.md
  - Tutorials:
      - Your own stage from a transfer function: tutorials/own-stage-tf.md
      - Your own stage from a measured FRF: tutorials/own-stage-frf.md
      - Design a CgLp-PID: tutorials/design-cglp-pid.md
      - A stage with resonances: tutorials/stage-resonances.md
      - Tune the band and verify it: tutorials/tune-band.md
      - Monte Carlo over noise seeds and bands: tutorials/monte-carlo.md
      - A stage that varies, plant sets: tutorials/plant-set.md
      - Mitigations beyond the band: tutorials/mitigations.md
      - Deploy to a real-time target: tutorials/deploy.md
  - Command line: cli.md
  - API reference:
      - Overview: api/index.md
      - Models: api/models.md
      - Measured plants: api/measured-plants.md
      - Reset elements: api/elements.md
      - Design: api/design.md
      - Sensor: api/sensor.md
      - Reset laws: api/reset-laws.md
      - Mitigation laws and observers: api/mitigations.md
      - Closed loop and signals: api/closed-loop.md
      - Describing functions: api/describing.md
      - Loop analysis: api/loop-analysis.md
      - Margins: api/margins.md
      - Plant sets: api/plant-sets.md
      - Stability: api/stability.md
      - Tuning: api/tuning.md
      - Sweeps: api/sweeps.md
      - Deployment: api/deployment.md
      - Configuration files: api/config.md
      - Examples and plotting: api/examples-plotting.md
      - Errors and warnings: api/errors.md
  - Performance: performance.md
  - On a cluster: cluster.md
  - Where the paper and resetband differ: differences.md
  - Changelog: changelog.md

markdown_extensions:
  - admonition
  - attr_list
  - footnotes
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

extra_css:
  - stylesheets/extra.css

extra_javascript:
  - javascripts/mathjax.js
  - javascripts/mathjax/tex-svg-full.js   # MathJax from the site itself (docs/hooks/offline_math.py), no CDN

plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: numpy
            extensions:
              - docs/griffe_roles.py
            show_root_heading: true
            show_root_full_path: false
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            line_length: 80   # signatures formatted by ruff (docs extra) to fit the page
            members_order: source
            merge_init_into_class: true
            show_if_no_docstring: false
            heading_level: 2
            filters: ["!^_"]
