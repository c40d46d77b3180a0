# The reference site: `mkdocs build --strict` (docs/documentation.md). MkDocs rather than Sphinx:
# the guides under docs/ are GitHub-flavoured Markdown, read on the repository's web view too, and
# MkDocs renders them as they are (Sphinx would need MyST and a second dialect of every link); the
# docstrings are Google style, which mkdocstrings reads with griffe without importing the package
# (no torch or Gymnasium at build time). Nothing is fetched from the network while building or
# reading: no Google fonts (theme.font: false), no social cards, no remote inventories.
site_name: stlreward
site_description: Signal Temporal Logic specifications as rewards for reinforcement learning
docs_dir: docs
site_dir: site
# Not pages: the hooks below, and what Python leaves beside them.
exclude_docs: |
  _hooks/
# Pages reached by links from the results pages (each run's report), not from the nav.
not_in_nav: |
  results/*/
watch:
  - README.md
  - stlreward

theme:
  name: material
  font: false
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

nav:
  - Home: index.md  # README.md, made the home page by the hook
  - Guides:  # docs/*.md that this list leaves out are appended by the hook
      - design.md
      - syntax.md
      - semantics.md
      - shaping.md
      - monitor.md
      - sweeps.md
      - adding_a_case_study.md
      - vectorized_ppo.md
      - envs/quadrotor.md
      - errors.md
      - performance.md
      - documentation.md
  - Results:
      - results/cartpole.md
      - results/table1-reading.md
      - results/quadrotor.md
      - results/quadrotor-history.md
      - results/vectorized-equivalence.md
  # One page per package under docs/api/ (a file holding `::: stlreward.PACKAGE`), listed by the
  # hook; a public package without one fails the build.
  - API reference: api/

hooks:
  - docs/_hooks/stlreward_site.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_options:
              ignore_init_summary: true
            merge_init_into_class: true
            heading_level: 1
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_submodules: false
            members_order: source
            filters: ["!^_"]
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: true
            show_symbol_type_heading: true
            show_symbol_type_toc: true
            extensions:
              - docs/_hooks/sphinx_roles.py

markdown_extensions:
  - toc:
      permalink: true
  - admonition
  - tables
  - pymdownx.superfences
  - pymdownx.highlight:
      use_pygments: true
  - pymdownx.inlinehilite

# Warnings (errors under --strict) for every link or anchor that leads nowhere.
validation:
  omitted_files: info
  not_found: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
