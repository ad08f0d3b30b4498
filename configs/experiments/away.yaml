# Savings without touching the evaluation (docs/results/away-from-the-evaluation.md): untyped
# keys with type words, plan reflexes, m = 2; the in-sample and held-out libraries beside one
# learned on the evaluated recipes at 4 other seeds (recap-seeds/, harecap-s2-seeds-plans/).
# harecap experiment configs/experiments/away.yaml --model sim --tasks 'synchronous/[0-4]_*'
# The training tasks instead: --set 'libraries=[{"source": "train", "size": 20}]'
baseline: ../recap-robotouille-sync.yaml
libraries:
  - {source: in_sample}
  - {source: heldout}
  - {source: seeds, size: 4}
library: {typed_ids: false, type_words: true}
grounder: {supports: [2], plan_reflexes: true}
report: {prices: "input=0.5,cached=0.05,output=1.5"}
