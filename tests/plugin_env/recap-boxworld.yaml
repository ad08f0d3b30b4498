# ReCAP on the boxworld plugin env (tests/test_plugin_env.py serves the model).
env: {kind: boxworld}
suite: {name: boxworld/all}
model: {kind: openai, model: boxworld-policy, tokenizer: none, api_key_env: HARECAP_NO_KEY}
agent: {kind: recap, prompt_pack: boxworld}
grounder: {kind: exact}
