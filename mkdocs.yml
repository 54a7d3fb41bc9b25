site_name: jumpctl
site_description: Dynamics, control and optimal design of jumping legs with a biarticular elastic link
strict: true
exclude_docs: |
  hooks.py
  __pycache__/

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The model and its equations: model.md
  - Command line: cli.md
  - Python API: api.md
  - Results: results.md

theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy

hooks:
  - docs/hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 2
            filters: ["!^_"]

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.superfences

extra_javascript:
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
