format: jb-book
root: book/intro
parts:
  - caption: Chapters
    chapters:
      - file: book/01_flow
      - file: book/02_lagrangian_chaos
      - file: book/03_control_problem
      - file: book/04_heuristics_pareto
      - file: book/05_tau_to_zero
      - file: book/06_q_learning
      - file: book/07_morl_results
      - file: book/08_policy_search
      - file: book/09_decision_time
      - file: book/10_knowledge
      - file: book/11_rough_flow
      - file: book/results
  - caption: Appendix
    chapters:
      - file: book/A1_open_choices
      - file: book/A2_paper_scale
      - file: book/A3_architecture
      - file: book/glossary
      - file: book/references
