# The offline demo on ALFWorld: ReCAP with harecap's SIMULATED LLM on the project's own tiny
# games (one per task type, built from the installed alfworld package; no data download).
# The simulated model's numbers exercise the pipeline; they are not a language model's results.
env: {kind: alfworld}
suite: {name: alfworld/tiny}
model: {kind: sim, profile: default, seed: 0}
agent: {kind: recap, prompt_pack: alfworld}
grounder: {kind: none}
workers: 2
