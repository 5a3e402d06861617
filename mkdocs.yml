# The documentation site: `make docs` builds it into site/ (mkdocs build --strict);
# tests/test_docs.py builds it too and fails on any warning, broken link or page left
# out of the nav.
site_name: kanegen
site_description: Symbolic code generation of serial-robot dynamics (POE + Kane) and sliding-mode control
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  *.py
hooks:
  - docs/hooks/cli_help.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: Light mode}

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            extensions:
              - docs/griffe_sphinx_roles.py:SphinxRoles
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2

nav:
  - Home: index.md
  - User guide:
      - Installing: guide/install.md
      - Describing a robot: guide/describing-a-robot.md
      - Calling a generated package: guide/calling.md
      - Kinematics and frames: guide/kinematics.md
      - Floating bases (legged robots): guide/floating-base.md
      - Friction and armature: guide/friction-and-armature.md
      - Derivatives and optimal control: guide/derivatives.md
      - JAX (jit, vmap, grad): guide/jax.md
      - PyTorch (autograd): guide/torch.md
      - JAX and PyTorch against adam: guide/adam.md
      - Regressor and base parameters: guide/regressor.md
      - Identification: guide/identification.md
      - Control laws: control.md
      - Simulation: guide/simulation.md
      - Simulation on contacts (solo12 standing): guide/contact-simulation.md
      - Optimal control on contacts (solo12 squat): guide/optimal-control.md
      - Batches, SIMD lanes and threads: guide/batches.md
      - Robustness and gain studies (sweeps): guide/sweeps.md
      - Using the C from C, C++ and CMake: guide/c-and-cpp.md
      - The generated package: guide/generated-code.md
      - The paper's experiment: paper.md
      - Benchmarking: guide/benchmarking.md
      - Command line: guide/cli.md
  - Design:
      - Conventions: guide/conventions.md
      - The derivation: guide/derivation.md
      - Source layout: guide/layout.md
      - What the tests check: guide/testing.md
  - Extending kanegen:
      - Add a joint type: recipes/add-a-joint-type.md
      - Add a backend: recipes/add-a-backend.md
      - Add a generated function: recipes/add-a-function.md
  - API reference:
      - codegen.robot: api/robot.md
      - codegen.loaders: api/loaders.md
      - codegen.manifest: api/manifest.md
      - codegen.gains: api/gains.md
      - Generation entry point: api/generate.md
      - sim.simulate and sim.metrics: api/simulate.md
      - sim.batch: api/batch.md
      - sim.rk4: api/rk4.md
      - sim.contact_simulation and sim.standing: api/contact_simulation.md
      - sim.adaptive: api/adaptive.md
      - sim.task_space and codegen.task_gains: api/task_space.md
  - Measurements:
      - Benchmarks (dated runs): benchmarks.md
      - Operation counts and generation time: operation_counts.md
      - Derivatives log: derivatives.md
      - Regressor log: regressor.md
      - Passivity torque and tanh timings: passivity_and_tanh_timings.md
      - Identification run on the Panda: identification.md
      - Sweep studies and engine rates: sweep.md
