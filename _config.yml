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

sphinx:
  extra_extensions:
    - sphinx_exercise
  local_extensions:
    lagpair_offline: book/_ext
  config:
    html_show_copyright: false
    nb_merge_streams: true
    suppress_warnings: ["mystnb.unknown_mime_type"]

html:
  use_repository_button: false
  use_issues_button: false
  home_page_in_navbar: true
