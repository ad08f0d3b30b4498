"""The composition root: turns a :class:`~harecap.config.RunConfig` into a run's parts.

This is the one place that knows what a method is made of: ReCAP is the ReCAP agent with the
exact shortcut (Robotouille) or no grounder (ALFWorld); HaReCAP is the same agent with a rule
library behind the shortcut; ReAct and CoT are the flat agents. Everything else receives its
parts ready-made.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Mapping, Sequence
from functools import partial
from typing import Any

from harecap import agents, demos, envs, llm, rules
from harecap.agents import AgentConfig
from harecap.agents.context import TokenCounter
from harecap.config import RunConfig, config_hash
from harecap.core import (
    Agent,
    ChatModel,
    Grounder,
    Message,
    Task,
    TextEnv,
)
from harecap.errors import ConfigError
from harecap.llm import serverinfo
from harecap.llm.config import ModelConfig, thinking_for_count
from harecap.runs.components import Components
from harecap.runs.episode import RunHeader, episode_id
from harecap.runs.preflight import check_server
from harecap.runs.tasks import suite_tasks
from harecap.sim.config import SimConfig
from harecap.sim.model import make_sim
from harecap.trajectory import Recorder


def build_components(cfg: RunConfig, *, tasks: Sequence[Task] | None = None) -> Components:
    """The selected tasks, shared model, grounder, env factory and agent factory of ``cfg``.

    ``tasks`` replaces the config's own selection (a run of tasks made elsewhere, e.g. the
    library-source seeds of an experiment).

    Raises:
        ConfigError: A part cannot be built from its config (the message says which).
        DataNotFoundError: The suite's data is missing.
    """
    tasks = list(tasks) if tasks is not None else suite_tasks(cfg)
    ids = envs.id_syntax(cfg.env.kind)
    model = make_run_model(cfg)
    grounder = rules.make_grounder(cfg.grounder, ids, env=cfg.env.kind)
    planner = rules.make_planner(cfg.grounder, ids, env=cfg.env.kind)
    count_tokens = prompt_counter(cfg)
    demo_of = demo_loader(cfg)
    agent_config, limit = context_budget(cfg, served_context(cfg.model))

    def make_agent(episode_model: ChatModel, recorder: Recorder, task: Task, k: int) -> Agent:
        return agents.make_agent(
            agent_config,
            episode_model,
            grounder,
            recorder=recorder,
            demo=demo_of(task),
            count_tokens=count_tokens,
            episode_id=episode_id(task.id, k),
            sample_index=k,
            planner=planner,
        )

    header = RunHeader(
        method=cfg.method,
        model=model_name(cfg, model),
        simulated_model=isinstance(cfg.model, SimConfig)
        or bool(getattr(model, "is_simulated", False)),
        config_hash=config_hash(cfg),
        id_syntax=ids,
        settings={**settings(cfg, grounder), "context_limit": limit},
    )
    make_env: Callable[[], TextEnv] = partial(envs.make_env, cfg.env)
    return Components(
        tasks=tasks,
        model=model,
        make_env=make_env,
        make_agent=make_agent,
        header=header,
        library_hash=library_hash(cfg),
        preflight=partial(check_server, cfg.model) if cfg.model.kind == "openai" else None,
    )


def context_budget(cfg: RunConfig, server_tokens: int | None) -> tuple[AgentConfig, dict[str, Any]]:
    """The agent config with the token budget the run uses, and what that limit is.

    A server that publishes a context smaller than ``agent.max_context_tokens`` sets the
    budget; the limit record (``tokens``, ``source``) goes into every ``episode_start`` and
    the run summary.

    >>> from harecap.config import config_from_data
    >>> cfg = config_from_data({"env": {"kind": "alfworld"}, "suite": {"name": "alfworld/tiny"},
    ...     "model": {"model": "m"}, "agent": {"kind": "recap", "prompt_pack": "alfworld"}})
    >>> agent, limit = context_budget(cfg, 8192)
    >>> agent.max_context_tokens, limit["source"]
    (8192, 'server')
    >>> context_budget(cfg, None)[1]
    {'tokens': 30000, 'source': 'config'}
    """
    configured = cfg.agent.max_context_tokens
    if configured is None:
        return cfg.agent, {"tokens": server_tokens, "source": "none"}
    if server_tokens is not None and server_tokens < configured:
        agent = cfg.agent.model_copy(update={"max_context_tokens": server_tokens})
        return agent, {"tokens": server_tokens, "source": "server"}
    return cfg.agent, {"tokens": configured, "source": "config"}


def served_context(model: ModelConfig | SimConfig) -> int | None:
    """The context size a served model publishes (``None`` for the sim and scripted models)."""
    if isinstance(model, SimConfig) or model.kind != "openai":
        return None
    return serverinfo.served_context(model)


def demo_loader(cfg: RunConfig) -> Callable[[Task], list[Message]]:
    """The one-shot demo of each task: one per Robotouille pack, one per ALFWorld task type.

    Demos are read once per task type and shared by the run's episodes.
    """
    loaded: dict[str, list[Message]] = {}
    pack, kind = cfg.agent.prompt_pack, agents.AGENTS.get(cfg.agent.kind).demo

    def demo_of(task: Task) -> list[Message]:
        task_type = str(task.meta.get("task_type", "")) if pack == "alfworld" else ""
        if task_type not in loaded:
            loaded[task_type] = demos.load_demo(pack, task_type or None, agent=kind)
        return loaded[task_type]

    return demo_of


def make_run_model(cfg: RunConfig) -> ChatModel:
    """The one model object of a run (``sim``: harecap's simulated LLM)."""
    if isinstance(cfg.model, SimConfig):
        if not envs.ENVS.get(cfg.env.kind).simulated:
            raise ConfigError(
                f"the simulated LLM (model.kind sim) does not know env.kind {cfg.env.kind!r}; "
                "run it against a served or scripted model"
            )
        config = cfg.model
        if isinstance(cfg.env, envs.RobotouilleEnvConfig):
            config = config.reading_from(cfg.env.data_dir)
        return make_sim(config)
    return llm.make_model(cfg.model)


def model_name(cfg: RunConfig, model: ChatModel) -> str:
    """The model name episodes record: the configured name, else what the model calls itself."""
    if isinstance(cfg.model, SimConfig):
        return cfg.model.model_name
    return cfg.model.model or model.name


def prompt_counter(cfg: RunConfig) -> TokenCounter | None:
    """The exact prompt-token counter for the agents' context budget, if a tokenizer is set."""
    if cfg.model.tokenizer == "none":
        return None
    counter = llm.get_counter(cfg.model.tokenizer)
    if isinstance(cfg.model, SimConfig):
        thinking = cfg.model.enable_thinking
    else:
        thinking = thinking_for_count(cfg.model)
    return partial(counter.count_prompt, enable_thinking=thinking)


def settings(cfg: RunConfig, grounder: Grounder) -> dict[str, Any]:
    """What ``episode_start.settings`` records: the label and each part's resolved config."""
    dump: Mapping[str, Any] = cfg.model_dump(mode="json")
    return {
        "label": cfg.display_label,
        "env": dump["env"],
        "suite": {k: dump["suite"][k] for k in ("name", "max_steps", "budget")},
        "model": dump["model"],
        "agent": dump["agent"],
        "grounder": {**dump["grounder"], "name": grounder.name},
        "limits": dump["limits"],
    }


def library_hash(cfg: RunConfig) -> str | None:
    """SHA-256 of the rule library file, or ``None`` when the grounder uses none."""
    path = cfg.grounder.library
    if path is None or not cfg.grounder.uses_library:
        return None
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as e:
        raise ConfigError(f"grounder.library {path}: cannot read it ({e.strerror})") from None
