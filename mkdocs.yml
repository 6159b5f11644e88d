site_name: dtnplan
site_description: MILP motion- and communication-planning of cooperating UAVs in a delay-tolerant network
docs_dir: docs
site_dir: artifacts/site
strict: true
hooks:
  - docs/hooks.py
nav:
  - Overview: index.md
  - Running plans: running.md
  - Scenario reference: scenarios.md
  - The planner: planner.md
  - Solve strategy: strategy.md
  - Terrain: terrain.md
  - Radio: radio.md
  - Exports: exports.md
  - Benchmarks: benchmarks.md
  - Results by date: results.md
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
exclude_docs: |
  hooks.py
