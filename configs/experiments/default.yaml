# The default experiment: the ReCAP baseline, rules learned from its successes, HaReCAP at
# m = 1, 2, 4 (the paper's protocol on one suite) and the held-out variant at m = 2.
# harecap experiment configs/experiments/default.yaml [--base-url URL] [--model NAME] [-w N]
# Another baseline: --set baseline=configs/recap-alfworld.yaml (a path from the current folder).
baseline: ../recap-robotouille-sync.yaml     # relative to this file
libraries:
  - {source: in_sample}                       # rules/all.json -> harecap-s<m>/
  - {source: heldout, supports: [2]}          # rules/fold<f>.json -> harecap-s2-heldout-<f>/
library: {typed_ids: true, type_words: false}
grounder: {supports: [1, 2, 4], plan_reflexes: false, shadow_rate: 0.0}
report: {seed: 0}
