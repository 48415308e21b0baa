# The documentation site: mkdocs build --strict (CI, .ci/run) writes it to site/ (git-ignored).
# Install: pip install -e ".[docs]". Serve locally: mkdocs serve.
site_name: regen_bench
site_description: A benchmark harness reproducing the ReGen (RWAE + BIP) ablation for human-robot interaction
docs_dir: docs
site_dir: site
use_directory_urls: false   # the built site also works opened from disk (site/index.html)
strict: true
exclude_docs: |
  _hooks/

theme:
  name: material
  font: false               # no web fonts: the site works offline and in CI's sandboxed browser
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

hooks:
  - docs/_hooks/repo_files.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - docs/_hooks/sphinx_roles.py:SphinxRoles
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 2
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]

markdown_extensions:
  - tables
  - admonition
  - attr_list
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Protocol and profiles: protocol.md
  - Configuration and variants: configuration.md
  - Data:
      - data/index.md
      - Synthetic set: data/synthetic.md
      - Real data sets: data/real.md
      - Bringing your own recordings: data/own-recordings.md
      - Coordinate frames: data/frames.md
      - Segmentation and review: data/segmentation.md
  - Methods:
      - The pipeline: methods/pipeline.md
      - BIP filters: methods/bip-filters.md
      - Adding a method or configuration: methods/adding.md
  - Running at scale: scale.md
  - Streaming API: streaming.md
  - The report: report.md
  - Benchmarks: benchmarks.md
  - Reference runs:
      - reference/index.md
      - Findings: reference/findings.md
      - synthetic: reference/synthetic.md
      - NuiSI: reference/nuisi.md
      - buetepage_hr: reference/buetepage_hr.md
  - API reference:
      - api/index.md
      - Pipeline: api/pipeline.md
      - Data: api/data.md
      - BIP: api/bip.md
      - Evaluation and reporting: api/reporting.md
