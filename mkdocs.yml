# Documentation site: `make docs` (mkdocs build --strict into site/). API pages: tools/gen_api_pages.py;
# gallery pages and figures: docs/gallery/make_gallery.py.
site_name: smm_dynamics
site_description: Dynamics, momentum-constrained Jacobians, singularities and CMG steering for satellite-mounted manipulators, on Pinocchio
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  gallery/make_gallery.py
theme:
  name: readthedocs
  navigation_depth: 3

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - pymdownx.superfences

hooks:
  - tools/mkdocs_hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            docstring_section_style: table
            heading_level: 2
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            show_if_no_docstring: false
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: true

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - User guide:
      - Conventions: conventions.md
      - Models: models.md
      - Jacobians: jacobians.md
      - Workspace: workspace.md
      - CMG clusters and steering: cmg.md
      - Control and simulation: control.md
      - Actuators: actuators.md
      - Scenarios: scenarios.md
      - Fidelity to the sources: fidelity.md
      - Viewer (meshcat): viewer.md
      - Benchmarks: benchmarks.md
  - Gallery:
      - gallery/index.md
      - gallery/valk2018.md
      - gallery/berry2016.md
      - gallery/titus1998.md
      - gallery/antonello2019.md
  - API reference:
      - api/index.md
      - api/dynamics.md
      - api/momentum.md
      - api/conventions.md
      - api/model.md
      - api/jacobians.md
      - api/singularity.md
      - api/workspace.md
      - api/cmg.md
      - api/actuators.md
      - api/bench_maps.md
      - api/control.md
      - api/fidelity.md
      - api/result.md
      - api/scenarios.md
      - api/sim.md
      - api/sweep.md
      - api/viz.md
      - api/exceptions.md
      - api/cli.md
      - api/workspace_cli.md
      - api/bench.md
  - References: references.md
