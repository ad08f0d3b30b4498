# The paper's whole design: ReCAP on Robotouille synchronous and asynchronous and on ALFWorld,
# one Robotouille library pooled over the successes of both splits, one ALFWorld library,
# HaReCAP at m = 1, 2, 4 on each suite, one report (no held-out variant: the paper has none).
# harecap experiment configs/experiments/paper.yaml [--base-url URL] [--model NAME] [-w N]
baselines:                                    # each into <out>/<suite>/
  robotouille-sync: ../recap-robotouille-sync.yaml
  robotouille-async: ../recap-robotouille-async.yaml
  alfworld: ../recap-alfworld.yaml
pool_suites: true                             # false: each split learns from its own run
libraries:
  - {source: in_sample}
grounder: {supports: [1, 2, 4]}
