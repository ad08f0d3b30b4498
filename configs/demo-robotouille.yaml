# The offline demo on Robotouille: ReCAP with harecap's SIMULATED LLM on a few short
# synchronous tasks. `harecap demo` runs the whole experiment on it (and on demo-alfworld.yaml);
# `harecap experiment configs/demo-robotouille.yaml` does the same for this benchmark alone.
# The simulated model's numbers exercise the pipeline; they are not a language model's results.
env: {kind: robotouille, goal_line: false}   # ReCAP's copy of the env has no goal line
suite:
  name: robotouille/synchronous
  tasks: ["synchronous/0_*", "synchronous/1_*", "synchronous/2_*", "synchronous/3_*",
          "synchronous/4_*", "synchronous/5_*"]
  seeds: [42, 84]
model: {kind: sim, profile: default, seed: 0}
agent: {kind: recap, prompt_pack: robotouille_sync}
grounder: {kind: exact}
workers: 2
