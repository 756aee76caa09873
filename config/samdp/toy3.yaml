# The 3-state SA-MDP of the seed's Appendix A, with the transitions of the erratum in
# shared/specs/paper_results.md (the extracted appendix text contradicts its own values).
#   S1: A1 stays (reward 0), A2 goes to S2 (reward 1)
#   S2: A1 stays (reward 1), A2 goes to S3 (reward 0)
#   S3: A1 stays (reward 1), A2 goes to S1 (reward 0)
# The adversary may show any state in place of any other.
gamma: 0.99
states: [S1, S2, S3]
actions: [A1, A2]
transitions:
  - {s: S1, a: A1, next: S1, p: 1.0, r: 0.0}
  - {s: S1, a: A2, next: S2, p: 1.0, r: 1.0}
  - {s: S2, a: A1, next: S2, p: 1.0, r: 1.0}
  - {s: S2, a: A2, next: S3, p: 1.0, r: 0.0}
  - {s: S3, a: A1, next: S3, p: 1.0, r: 1.0}
  - {s: S3, a: A2, next: S1, p: 1.0, r: 0.0}
perturbation:
  S1: [S1, S2, S3]
  S2: [S1, S2, S3]
  S3: [S1, S2, S3]
