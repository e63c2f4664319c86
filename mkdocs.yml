# The documentation site: `mkdocs build --strict` (tests/test_docs.py runs it in CI, so a
# broken link, a missing page or an unresolved API reference fails the suite).
# Generated pages (docs/reference/scenario.md, cli.md, params.md, and every table between
# `<!-- generated: ... -->` markers) come from `python docs/generate.py`.
site_name: pushsim
site_description: Humanoid push recovery in MuJoCo - Kamioka et al., ICRA 2018, on an E2-DR-class robot
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  data/
  generate.py
  hooks.py
hooks:
  - docs/hooks.py
theme:
  name: material
  font: false          # no web fonts fetched by the pages
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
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
  - pymdownx.details
  - pymdownx.snippets:      # the components' READMEs and the changelog, included as pages
      base_path: ["."]
      check_paths: true
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Architecture: architecture.md
  - The planner: planner.md
  - The stabilizer: stabilizer.md
  - Experiments: experiments.md
  - The robot model: robot.md
  - Results:
      - Overview: results/index.md
      - The paper's experiment: results/paper.md
      - Push-recovery maps: results/maps.md
      - Capability and ablations: results/capability.md
      - IHMC's push protocol: results/protocol.md
      - Realism: results/realism.md
      - Falls, explained: results/falls.md
      - Performance: results/performance.md
  - Reference:
      - Scenario files: reference/scenario.md
      - Command line: reference/cli.md
      - Controller constants: reference/params.md
      - Python API: reference/api.md
  - Lab notebook: notebook.md
  - Changelog: changelog.md
