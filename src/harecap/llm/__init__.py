"""Chat models: the OpenAI-compatible client, test doubles, wrappers and token counting."""
