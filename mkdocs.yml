site_name: usv-stackelberg
site_description: Disturbance-rejecting trajectory tracking of surface vessels as a Stackelberg game
repo_url: https://github.com/usv-stackelberg/usv-stackelberg
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    scheme: default
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: info
    unrecognized_links: warn
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            heading_level: 2
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Guides:
      - The environments: guides/envs.md
      - Scenarios: guides/scenarios.md
      - Controllers (and yours): guides/controllers.md
      - The learner and its ground truth: guides/learner.md
      - The paper reproduction: guides/paper.md
      - The benchmark and its metrics: guides/benchmark.md
      - The optimum and regret: guides/optimum.md
      - The baselines: guides/baselines.md
      - Sweeps: guides/sweeps.md
      - Model files and long jobs: guides/model-files.md
      - The RL ecosystem: guides/ecosystem.md
  - The method: method.md
  - Findings: findings.md
  - Design: design.md
  - Speed: speed.md
  - API reference:
      - usv_envs: reference/usv_envs.md
      - stackelberg_irl: reference/stackelberg_irl.md
      - baselines: reference/baselines.md
  - Changelog: changelog.md
  - Development: development.md
