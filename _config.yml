title: "lagpair: Taming Lagrangian chaos with multi-objective RL"
author: lagpair developers
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns: [_build, .venv, .pytest_cache, "**/.pytest_cache", results, tools, .ci, book/_ext, "**.ipynb_checkpoints", README.md, tests, benchmarks, lagpair]

execute:
  execute_notebooks: force
  timeout: 600
  allow_errors: false
  stderr_output: remove-warn

parse:
  myst_enable_extensions:
    - amsmath
    - dollarmath
    - colon_fence
    - deflist
    - substitution

# references: book/references.bib, cited with {cite:p}`key`, listed on book/references.md
# (Jupyter Book 1 reads bibtex_bibfiles at the top level, relative to the book root)
bibtex_bibfiles:
  - book/references.bib

sphinx:
  extra_extensions:
    - sphinx_exercise
    - sphinxcontrib.bibtex
  local_extensions:
    lagpair_offline: book/_ext
  config:
    html_show_copyright: false
    nb_merge_streams: true
    # in-text citations as (Author et al., year); Jupyter Book passes only bibtex_bibfiles through
    bibtex_reference_style: author_year
    # results tables (lagpair.analyses.tables) are text/markdown outputs: render them as MyST, so that
    # pipe tables and $math$ in their cells work (commonmark, the default, has neither)
    nb_render_markdown_format: myst
    suppress_warnings: ["mystnb.unknown_mime_type"]

html:
  use_repository_button: false
  use_issues_button: false
  home_page_in_navbar: true
