site_name: synergrasp
site_description: Grasp analysis of hands driven by postural synergies (Gabiccini et al., Auton. Robots 2011)
docs_dir: docs
strict: true
theme:
  name: material
  font: false
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Conventions: conventions.md
  - Glossary: glossary.md
  - Architecture: architecture.md
  - Concepts:
      - Contacts and the grasp matrix G: concepts/grasp-matrix.md
      - Hand Jacobian J: concepts/hand-jacobian.md
      - Compliance and stiffness K: concepts/stiffness.md
      - Synergies S: concepts/synergies.md
      - Internal forces E_s, P_s: concepts/internal-forces.md
      - The efficient algorithm: concepts/efficient-algorithm.md
      - Ranks of the subspaces: concepts/ranks.md
      - Force closure: concepts/force-closure.md
      - Grasping-force optimisation: concepts/optimization.md
      - Barrier quality index V: concepts/barrier.md
      - Grasp quality metrics: concepts/metrics.md
      - Viewing a grasp: concepts/view.md
      - Hands from model files: concepts/hands.md
      - Objects and contacts from geometry: concepts/objects.md
      - Grasp planning: concepts/planning.md
      - Many grasp models at once: concepts/batch-model.md
  - Examples: examples.md
  - Coming from SynGrasp: coming-from-syngrasp.md
  - Performance: performance.md
  - Reference:
      - Grasp files: reference/grasp-file.md
      - Sweep files: reference/sweep-file.md
      - Sweep output: reference/sweep-output.md
      - Command line: reference/cli.md
      - Errors: reference/errors.md
      - Python API: reference/api.md
hooks:
  - tools/mkdocs_hooks.py
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
            show_signature_annotations: false
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
