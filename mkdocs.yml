# The user guide and API reference: `mkdocs build --strict` (offline, ~seconds), output in site/.
site_name: stc — sliding-mode task control
site_description: Task-priority robot control with sliding-mode constraints, solved by recursive pseudoinverse or cascaded QPs
docs_dir: docs
site_dir: site
strict: true
use_directory_urls: true
# a link to a missing page or heading fails the strict build (anchors are only "info" by default)
validation:
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

theme:
  name: material
  # no Google Fonts: the build and the pages must not need the network
  font: false
  features:
    - navigation.sections
    - navigation.indexes
    - content.code.copy

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          # the packages are read from source (griffe, static): no import, so neither MuJoCo nor
          # the QP solvers need to be installed to build the site
          paths: [.]
          options:
            # reST roles and math blocks of the docstrings, read as Markdown (docs/_ext/)
            extensions:
              - docs/_ext/griffe_rst_roles.py:RstRoles
            docstring_options:
              # the docstrings give array shapes in prose ("``(m, n)`` task matrix") and many
              # parameters are unannotated numpy arrays; a missing type is not a docs defect
              warn_missing_types: false
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: true
            heading_level: 2

not_in_nav: |
  /sweep_000/*

exclude_docs: |
  /_ext/

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Your robot and stack: robot-and-stack.md
  - Your stack in TOML: stack-config.md
  - Your own controller: own-controller.md
  - Formulations: formulations.md
  - Discrete switching: discrete-switching.md
  - Backends: backends.md
  - Reproduction:
      - Overview: reproduction.md
      - "001 belt grinding": reproduction_001.md
      - "002 cooperative sanding": reproduction_002.md
      - "003 tracking": reproduction_003.md
      - "000 DC-motor study": dc_motor.md
      - "000 equation-to-code map": controllers/000.md
      - Design studies: design_studies.md
  - Reliability: reliability.md
  - Performance: performance.md
  - Code generation: codegen.md
  - Outputs: outputs.md
  - API reference:
      - api/index.md
      - stc.hierarchy: api/stc.hierarchy.md
      - stc.rank: api/stc.rank.md
      - stc.robot: api/stc.robot.md
      - stc.robots: api/stc.robots.md
      - stc.smc: api/stc.smc.md
      - stc.tasks: api/stc.tasks.md
      - stc.errors: api/stc.errors.md
      - stc.config: api/stc.config.md
      - solvers.registry: api/solvers.registry.md
      - solvers.pinv: api/solvers.pinv.md
      - solvers.pinv_active_set: api/solvers.pinv_active_set.md
      - solvers.cascade: api/solvers.cascade.md
      - solvers.cascade_inequality: api/solvers.cascade_inequality.md
      - solvers.lexicographic: api/solvers.lexicographic.md
      - solvers.qp: api/solvers.qp.md
      - solvers.qp.base: api/solvers.qp.base.md
      - solvers.replay: api/solvers.replay.md
      - solvers.equivalence: api/solvers.equivalence.md
      - sim.plant: api/sim.plant.md
      - sim.loop: api/sim.loop.md
      - sim.record: api/sim.record.md
