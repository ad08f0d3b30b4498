"""The simulated LLM: an offline stand-in that answers the agents' real prompts."""
