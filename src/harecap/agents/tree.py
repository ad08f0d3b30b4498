"""ReCAP's plan tree: nodes, a cursor and the three-way branch, with no I/O.

:class:`PlanTree` is the state machine of the official code's main loop. ``apply(reply,
observation)`` takes the parsed reply of the current node and says what happens next: execute an
action, descend into a new child, send another prompt, or stop. ``executed(observation)`` moves
back to the parent after the env step. The agent (``recap.py``) does the talking; this module only
decides.

The three-way branch (spec section 1.3), for the current node's reply ``S``:

* (A) descending (``down``) and ``len(S) == 1``: a grounding attempt. If ``S[0]`` is exactly a
  valid action it is executed; otherwise the FAIL prompt goes to the parent (to the root itself, or
  the agent ends, when the root fails: ``root_fail``).
* (B) ``S == []``: the node is complete; the parent is asked to refine the rest of its plan, or to
  judge whether it is done. At the root the agent ends.
* (C) otherwise (two or more items, or one item while returning): descend into a new child named
  ``S[0]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from harecap.agents.config import RootFail
from harecap.agents.prompts import Prompt
from harecap.agents.replies import PlanReply
from harecap.core import Observation
from harecap.errors import HarecapError
from harecap.trajectory import NodePopReason


@dataclass(eq=False)
class PlanNode:
    """One task of the plan, with every reply the model gave for it.

    ``replies`` is the original's ``info_list``; ``observations`` (``obs_list``) holds the
    observation text at each reply.
    """

    id: str
    task: str
    depth: int
    parent: PlanNode | None = None
    replies: list[PlanReply] = field(default_factory=list)
    observations: list[str] = field(default_factory=list)
    children: list[PlanNode] = field(default_factory=list)

    @property
    def latest(self) -> PlanReply:
        """The node's latest reply; its plan is the node's current plan."""
        if not self.replies:
            raise HarecapError(f"node {self.id} ({self.task!r}) has no reply yet")
        return self.replies[-1]


@dataclass(frozen=True, slots=True)
class Pop:
    """Control left ``node`` for its parent (or for good, at the root)."""

    node: PlanNode
    reason: NodePopReason


@dataclass(frozen=True, slots=True)
class Ask:
    """Send ``prompt`` to the model next, addressed to the tree's current node."""

    prompt: Prompt
    pop: Pop | None = None
    root_fail: bool = False
    """The root's own grounding failed and the FAIL prompt goes back to the root."""


@dataclass(frozen=True, slots=True)
class Descend:
    """A new child was created and is current; ``prompt`` is its DOWN prompt.

    The agent asks its grounder before sending it.
    """

    child: PlanNode
    prompt: Prompt


@dataclass(frozen=True, slots=True)
class Execute:
    """The current node is a leaf: execute ``action``, then call ``PlanTree.executed``."""

    node: PlanNode
    action: str


@dataclass(frozen=True, slots=True)
class Stop:
    """The agent is done; ``reason`` is a :class:`harecap.core.Finish` reason."""

    reason: str
    pop: Pop | None = None
    root_fail: bool = False


Outcome = Ask | Descend | Execute | Stop

ROOT_DONE = "root_declared_done"
"""The root answered an empty list: the agent believes the goal is reached."""
ROOT_EXECUTED = "root_executed_action"
"""The root's answer was a single valid action; after it the original agent ends."""
ROOT_FAILED = "root_failed_grounding"
"""The root answered a single invalid action and ``root_fail="finish"``."""


class PlanTree:
    """The plan and the cursor of one episode; every transition is a method, none does I/O.

    >>> tree = PlanTree("make tea")
    >>> obs = Observation(text="kitchen", valid_actions=("boil water", "Do nothing"))
    >>> tree.initial_prompt(obs).kind
    'init'
    >>> type(tree.apply(PlanReply("plan", ("heat water", "steep")), obs)).__name__
    'Descend'
    >>> step = tree.apply(PlanReply("leaf", ("boil water",)), obs)
    >>> step.node.id, step.action
    ('n1', 'boil water')
    >>> tree.executed(obs).prompt.kind
    'leaf_up'
    """

    def __init__(
        self, goal: str, *, max_depth: int | None = None, root_fail: RootFail = "target_root"
    ) -> None:
        self.root = PlanNode(id="n0", task=goal, depth=0)
        self.nodes: list[PlanNode] = [self.root]
        self.cursor: PlanNode | None = self.root
        """The current node; ``None`` once the agent is done."""
        self.down = True
        """The original's flag: True right after a descent (and at the root's first reply)."""
        self.max_depth = max_depth
        self.root_fail: RootFail = root_fail
        self._executing: PlanNode | None = None

    def initial_prompt(self, observation: Observation) -> Prompt:
        """The INIT prompt of the root."""
        return Prompt(kind="init", task=self.root.task, observation=observation)

    def current(self) -> PlanNode:
        """The current node; raises once the agent is done."""
        if self.cursor is None:
            raise HarecapError("the plan is finished; reset the agent for a new episode")
        return self.cursor

    def apply(self, reply: PlanReply, observation: Observation) -> Outcome:
        """Record ``reply`` at the current node and take the spec's three-way branch."""
        if self._executing is not None:
            raise HarecapError("an action is pending; call executed() with the env's answer")
        node = self.current()
        node.replies.append(reply)
        node.observations.append(observation.text)
        subtasks = reply.subtasks
        at_limit = self.max_depth is not None and node.depth >= self.max_depth
        if (self.down and len(subtasks) == 1) or (at_limit and subtasks):
            return self._ground(node, subtasks[0], observation)
        if not subtasks:
            return self._complete(node)
        return self._descend(node, subtasks[0])

    def _ground(self, node: PlanNode, action: str, observation: Observation) -> Outcome:
        if action in observation.valid_actions:
            self._executing = node
            return Execute(node=node, action=action)
        self.down = False
        parent = node.parent
        if parent is None:
            if self.root_fail == "finish":
                self.cursor = None
                return Stop(ROOT_FAILED, pop=Pop(node, "failed_grounding"), root_fail=True)
            return Ask(_fail_prompt(node, action, observation), root_fail=True)
        self.cursor = parent
        return Ask(_fail_prompt(parent, action, observation), pop=Pop(node, "failed_grounding"))

    def _complete(self, node: PlanNode) -> Outcome:
        parent = node.parent
        if parent is None:
            self.cursor = None
            return Stop(ROOT_DONE, pop=Pop(node, "root_done"))
        self.down = False
        self.cursor = parent
        remaining = parent.latest.subtasks[1:]
        prompt = Prompt(
            kind="nonleaf_up" if remaining else "nonleaf_judge_done",
            task=parent.task,
            done=node.task,
            think=parent.latest.think,
            subtasks=remaining,
        )
        return Ask(prompt, pop=Pop(node, "declared_done"))

    def _descend(self, node: PlanNode, task: str) -> Descend:
        child = PlanNode(id=f"n{len(self.nodes)}", task=task, depth=node.depth + 1, parent=node)
        node.children.append(child)
        self.nodes.append(child)
        self.cursor = child
        self.down = True
        at_limit = self.max_depth is not None and child.depth >= self.max_depth
        return Descend(child=child, prompt=Prompt(kind="down", task=task, max_depth=at_limit))

    def executed(self, observation: Observation) -> Ask | Stop:
        """Return to the parent after the pending action was executed.

        The parent gets a leaf prompt with ``observation``; if the root itself executed the
        action, the agent stops.
        """
        node = self._executing
        if node is None:
            raise HarecapError("no action is pending; executed() follows an Execute outcome")
        self._executing = None
        self.down = False
        pop = Pop(node, "executed")
        parent = node.parent
        if parent is None:
            self.cursor = None
            return Stop(ROOT_EXECUTED, pop=pop)
        self.cursor = parent
        remaining = parent.latest.subtasks[1:]
        prompt = Prompt(
            kind="leaf_up" if remaining else "leaf_judge_done",
            task=parent.task,
            observation=observation,
            done=node.task,
            think=parent.latest.think,
            subtasks=remaining,
        )
        return Ask(prompt, pop=pop)

    @property
    def pending(self) -> PlanNode | None:
        """The node whose action awaits execution, if any."""
        return self._executing


def _fail_prompt(target: PlanNode, failed: str, observation: Observation) -> Prompt:
    return Prompt(
        kind="fail",
        task=target.task,
        observation=observation,
        think=target.latest.think,
        subtasks=target.latest.subtasks,
        failed=failed,
    )
