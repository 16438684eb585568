site_name: practicecli
site_description: Reproduce the 'Practice' DQN thesis (Kancharla, 2019)
docs_dir: docs
strict: true
theme:
  name: material
nav:
  - Home: index.md
  - Quickstart: quickstart.md
  - The thesis and our reading: methods.md
  - Readings: readings.md
  - Results: results.md
  - Look and share (HTML report, TensorBoard): look.md
  - Reproduction guide: reproduce.md
  - Commands: commands.md
  - Performance: performance.md
  - Reliability and resume: reliability.md
  - Running on a cluster: cluster.md
  - The results store: store.md
  - Security: security.md
  - Architecture: architecture.md
  - Extending: extending.md
  - Atari: atari.md
  - Atari at 100k steps: atari100k.md
  - Report of the banked evidence (quick): evidence/report.md
  - The paper runs (issue 17):
      - Report: evidence/paper/report.md
      - fig6.1: evidence/paper/fig6.1.md
      - table5.1: evidence/paper/table5.1.md
  - Dated pages:
      - Performance, 2026-12-14/15: performance-2026-12-15.md
      - Quick samples, 2026-12-15/16: results-2026-12-16.md
      - Quick report, 2026-12-16: quick/report.md
      - Quick fig6.1, 2026-12-16: quick/fig6.1.md
      - Quick table5.1, 2026-12-16: quick/table5.1.md
markdown_extensions:
  - tables
  - toc:
      permalink: true
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
