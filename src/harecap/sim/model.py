"""``SimModel``: the simulated LLM as a :class:`~harecap.core.ChatModel`, and as an HTTP responder.

Each reply is a pure function of the request's messages and the seed: the model reads the
conversation (:mod:`harecap.sim.reading`), asks the environment's knowledge what to do
(:mod:`harecap.sim.robotouille`, :mod:`harecap.sim.alfworld`), words the answer and applies the
error model. Its replies keep no state about conversations; its memo tables only make it faster.

JSON mode (``SimConfig.json_mode``, or ``response_format`` json_object in a served request)
plays a server's constrained decoding: a ReCAP reply that the error model would have broken is
sent as valid JSON instead, and nothing else changes.

Usage is reported as a server would: prompt tokens of the rendered chat template and completion
tokens of the reply, counted with the real Qwen tokenizer, ``usage_source="server"``, and, for
calls that name their episode, the cached tokens of a prefix-caching server
(:mod:`harecap.sim.prefix`: the common prefix with the episode's previous request). Requests
served over HTTP name no episode; they report the longest common prefix with the recent requests
served (a server's shared cache).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from harecap.core import CallContext, Completion, Message, Usage
from harecap.llm.chat_template import Family, render_prompt
from harecap.llm.tokens import QwenCounter, get_counter
from harecap.sim.alfworld import Household
from harecap.sim.config import FITTED, Benchmark, SimConfig, SimRates, benchmark_for
from harecap.sim.errors import Dice, make_dice
from harecap.sim.memo import Memo, digest
from harecap.sim.prefix import PrefixCache, RecentPrefixes
from harecap.sim.reading import Reading, read
from harecap.sim.replies import (
    PlanAnswer,
    StepAnswer,
    malformed_plan,
    malformed_step,
    render_plan,
    render_step,
)
from harecap.sim.robotouille import RobotouilleKnowledge
from harecap.sim.robotouille_policy import Kitchen

NOT_AN_AGENT = (
    "This is harecap's simulated LLM (a stand-in for tests and demos, not a model). It answers "
    "the prompts of harecap's ReCAP, ReAct and CoT agents only."
)
_SPECIAL = ("<think>", "</think>", "<tool_response>", "<|im_start|>", "<|im_end|>")


_NO_KITCHEN = "I see no observation of the kitchen yet."


class SimModel:
    """harecap's simulated LLM: deterministic, offline, clearly labelled.

    >>> model = SimModel(SimConfig(tokenizer="none"))
    >>> model.name, model.is_simulated
    ('sim:default', True)
    >>> model.complete([Message("user", "hello")]).text.startswith("This is harecap's simulated")
    True
    """

    is_simulated = True
    """Runs record ``simulated_model: true`` for any model with this attribute set."""

    def __init__(self, config: SimConfig | None = None) -> None:
        self.config = config or SimConfig()
        self.rates = self.config.effective_rates()
        self._by_benchmark: dict[Benchmark | None, SimRates] = {}
        self.counter: QwenCounter | None = (
            None if self.config.tokenizer == "none" else get_counter(self.config.tokenizer)
        )
        self.kitchen = RobotouilleKnowledge(self.config.robotouille_dir)
        self._counts: Memo[tuple[str, str], int] = Memo(50_000)
        self._prefixes = PrefixCache()
        self._served = RecentPrefixes()

    @property
    def name(self) -> str:
        return self.config.model_name

    def complete(
        self, messages: Sequence[Message], *, context: CallContext | None = None
    ) -> Completion:
        """Answer one request; ``context`` names the episode for the prefix cache only.

        Replies depend on the messages (and the JSON mode) only; the episode decides
        ``usage.cached_tokens``.
        """
        episode = None
        if context is not None and context.episode_id:
            episode = f"{context.episode_id}\0{context.sample_index}"
        return self.answer(
            messages,
            enable_thinking=self.config.enable_thinking,
            episode=episode,
            json_mode=bool(self.config.json_mode),
        )

    def answer(
        self,
        messages: Sequence[Message],
        *,
        enable_thinking: bool | None,
        episode: str | None = None,
        served: bool = False,
        json_mode: bool = False,
    ) -> Completion:
        """The completion for ``messages``, counting the prompt with ``enable_thinking``.

        With ``episode``, ``usage.cached_tokens`` is the prompt's common prefix in tokens with
        that episode's previous request; with ``served`` (an HTTP request, which names no
        episode), its longest common prefix with the recent requests served (``None`` with
        neither: no cache is simulated). With ``json_mode``, no ReCAP reply is unparsable.
        """
        started = time.perf_counter()
        text = self.reply(messages, json_mode=json_mode)
        usage = Usage()
        prompt = completion = None
        if self.counter is not None:
            prompt = self.count_prompt(messages, enable_thinking=enable_thinking)
            completion = self.counter.count_text(text)
            cached = None
            if episode is not None or served:
                cached = self.cached_prompt_tokens(episode, messages, enable_thinking, prompt)
            usage = Usage(prompt_tokens=prompt, completion_tokens=completion, cached_tokens=cached)
        if self.config.latency_s > 0:
            time.sleep(self.config.latency_s)
        return Completion(
            text=text,
            usage=usage,
            model=self.name,
            usage_source="server" if self.counter is not None else "none",
            local_prompt_tokens=prompt,
            local_completion_tokens=completion,
            token_counter=None if self.counter is None else self.counter.name,
            latency_s=time.perf_counter() - started,
            finish_reason="stop",
        )

    def responder(self, messages: list[Message], body: dict[str, Any]) -> Completion:
        """The test server's hook: answer an HTTP request (its ``enable_thinking`` is honoured)."""
        kwargs = body.get("chat_template_kwargs")
        thinking = kwargs.get("enable_thinking") if isinstance(kwargs, dict) else None
        if not isinstance(thinking, bool):
            thinking = self.config.enable_thinking
        json_mode = body.get("response_format") == {"type": "json_object"}
        return self.answer(messages, enable_thinking=thinking, served=True, json_mode=json_mode)

    # -- replies -----------------------------------------------------------------------

    def reply(self, messages: Sequence[Message], *, json_mode: bool = False) -> str:
        """The reply text: a pure function of the messages, the seed and the JSON mode."""
        reading = read(messages)
        if reading.protocol == "unknown" or reading.env is None:
            return NOT_AN_AGENT
        dice = self._dice(reading, messages)
        if reading.protocol == "recap":
            answer = self._plan(reading, dice)
            if dice.slip("json_error", 1) and not json_mode:
                return malformed_plan(answer, dice.draw("malformed"))
            return render_plan(answer)
        step = self._step(reading, dice)
        if dice.slip("json_error", 1):
            return malformed_step(step, dice.draw("malformed"))
        return render_step(step)

    def false_finish_odds(self, messages: Sequence[Message]) -> tuple[float, bool] | None:
        """A ReCAP root judgement's chance of a false finish, and whether this request drew it.

        ``None`` when the request is not a root judgement (the first prompt, a subtask's prompt,
        a flat baseline's step, or a kitchen not shown yet). It is the rate and draw the reply
        uses, from the same dice and scope.
        """
        reading = read(messages)
        if reading.protocol != "recap" or reading.env is None or reading.kind == "init":
            return None
        if reading.task != reading.goal:
            return None
        dice = self._dice(reading, messages)
        player = self._player(reading, dice)
        if player is None:
            return None
        scope = player.finish_scope()
        return dice.rate("false_finish", scope), dice.slip("false_finish", scope)

    def _dice(self, reading: Reading, messages: Sequence[Message]) -> Dice:
        request = digest(self.config.seed, *(f"{m.role}\0{m.content}" for m in messages))
        return make_dice(self._rates(reading), self.config.seed, reading.init_message, request)

    def _rates(self, reading: Reading) -> SimRates:
        """The rates for the request's benchmark: a fitted profile's own, else the profile's."""
        if not FITTED.get(self.config.profile):
            return self.rates
        split = ""
        if reading.env == "robotouille":
            problem = self.kitchen.problem_for(reading.goal)
            split = "" if problem is None else problem.name.partition("/")[0]
        benchmark = benchmark_for(reading.env or "alfworld", split)
        if benchmark not in self._by_benchmark:
            self._by_benchmark[benchmark] = self.config.effective_rates(benchmark)
        return self._by_benchmark[benchmark]

    def _plan(self, reading: Reading, dice: Dice) -> PlanAnswer:
        player = self._player(reading, dice)
        return player.recap() if player is not None else PlanAnswer(_NO_KITCHEN, ())

    def _step(self, reading: Reading, dice: Dice) -> StepAnswer:
        player = self._player(reading, dice)
        return player.step() if player is not None else StepAnswer(_NO_KITCHEN, "Do nothing")

    def _player(self, reading: Reading, dice: Dice) -> Kitchen | Household | None:
        """The policy that answers ``reading``; ``None``: no kitchen observation is shown yet."""
        if reading.env != "robotouille":
            return Household(reading, dice)
        view = self.kitchen.view(reading)
        return Kitchen(reading, view, dice) if view is not None else None

    # -- usage -------------------------------------------------------------------------

    def cached_prompt_tokens(
        self,
        episode: str | None,
        messages: Sequence[Message],
        enable_thinking: bool | None,
        prompt_tokens: int,
    ) -> int:
        """Tokens a prefix cache would hold for this prompt.

        The common prefix with the episode's last prompt; with ``episode`` ``None``, with the
        recent prompts served over HTTP.
        """
        counter = self.counter
        if counter is None:
            return 0
        family: Family = self.config.tokenizer  # type: ignore[assignment]
        ids = counter.encode(
            render_prompt(messages, family=family, enable_thinking=enable_thinking)
        )
        held = (
            self._served.cached_tokens(ids)
            if episode is None
            else self._prefixes.cached_tokens(episode, ids)
        )
        return max(0, min(held, prompt_tokens - 1))

    def count_prompt(self, messages: Sequence[Message], *, enable_thinking: bool | None) -> int:
        """Prompt tokens of the rendered chat template, summed per message (exact for ChatML).

        Every turn is wrapped in special tokens, which the tokenizer never merges across, so the
        count of the whole prompt is the sum of the turns' counts plus the generation prompt's.
        Conversations whose turns hold thinking or special-token text are counted whole.
        """
        counter = self.counter
        if counter is None:
            return 0
        family: Family = self.config.tokenizer  # type: ignore[assignment]
        if family == "qwen2.5" or any(s in m.content for m in messages for s in _SPECIAL):
            return counter.count_prompt(messages, enable_thinking=enable_thinking)
        total = counter.count_text(
            render_prompt([], family=family, enable_thinking=enable_thinking)
        )
        for message in messages:
            key = (message.role, message.content)
            count = self._counts.get(key)
            if count is None:
                turn = render_prompt([message], family=family, add_generation_prompt=False)
                count = counter.count_text(turn)
                self._counts.put(key, count)
            total += count
        return total


def make_sim(config: SimConfig | None = None) -> SimModel:
    """The simulated LLM ``config`` describes (default: profile ``default``, seed 0)."""
    return SimModel(config)
