"""Chat models: the OpenAI-compatible client, test doubles, the response cache, token counts.

Build a model from its config with :func:`make_model`:

>>> model = make_model(ModelConfig(kind="scripted", replies=("hello",)))
>>> model.complete([Message("user", "hi")]).text
'hello'

Importing this package does not import the ``openai`` SDK or load a tokenizer; both happen
when first used.
"""

from harecap.core import ChatModel, Message  # noqa: F401  # Message: for the example
from harecap.errors import ConfigError
from harecap.llm.cache import CachedModel
from harecap.llm.config import ModelConfig
from harecap.llm.openai_compat import OpenAICompatModel
from harecap.llm.scripted import FunctionModel, ScriptedModel
from harecap.llm.tokens import TokenCounter, get_counter

__all__ = [
    "CachedModel",
    "FunctionModel",
    "ModelConfig",
    "OpenAICompatModel",
    "ScriptedModel",
    "TokenCounter",
    "get_counter",
    "make_model",
]


def make_model(config: ModelConfig) -> ChatModel:
    """The model ``config`` describes, wrapped in a :class:`CachedModel` when ``config.cache``.

    Raises:
        ConfigError: ``kind`` is ``sim`` (built by ``harecap.sim``) or the config is incomplete.
    """
    counter = None if config.tokenizer == "none" else get_counter(config.tokenizer)
    model: ChatModel
    match config.kind:
        case "openai":
            model = OpenAICompatModel(config, counter=counter)
        case "scripted":
            model = ScriptedModel(config.replies, name=config.model or "scripted", counter=counter)
        case "sim":
            raise ConfigError(
                "model.kind 'sim' is built by harecap.sim (the simulated LLM needs the env), not "
                "by harecap.llm.make_model; build it with harecap.sim's factory"
            )
    if config.cache:
        model = CachedModel(model, config.cache_dir)
    return model
