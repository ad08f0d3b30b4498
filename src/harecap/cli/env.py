"""`harecap env`: play, dump and list environments.

The group has one sub-group per verb (``play``, ``dump``, ``list``); each environment has its
own command to them, so ``harecap env dump robotouille ...`` and ``harecap env dump alfworld ...``
take the options that fit their env.
"""

from collections.abc import Callable

import typer

from harecap.cli import env_alfworld, env_robotouille

_EXAMPLE = "robotouille --task synchronous/0_cheese_sandwich --seed 42"


def _group(help_text: str, example: str) -> typer.Typer:
    return typer.Typer(
        no_args_is_help=True, help=help_text, epilog=f"Example: harecap env {example}"
    )


app = _group("Play, dump and list environments.", f"play {_EXAMPLE}")
play_app = _group("Play an environment yourself, at a prompt.", f"play {_EXAMPLE}")
dump_app = _group("Print an episode as one JSON object (conformance output).", f"dump {_EXAMPLE}")
list_app = _group("List the tasks or games of a split.", "list robotouille --split synchronous")
app.add_typer(play_app, name="play")
app.add_typer(dump_app, name="dump")
app.add_typer(list_app, name="list")


_Command = Callable[..., None]


def _add_env_commands() -> None:
    """Each environment's play, dump and list commands, under its name in the verb groups."""
    commands: dict[str, tuple[_Command, _Command, _Command]] = {
        "robotouille": (env_robotouille.play_robotouille, env_robotouille.dump_robotouille,
                        env_robotouille.list_robotouille),
        "alfworld": (env_alfworld.play_alfworld, env_alfworld.dump_alfworld,
                     env_alfworld.list_alfworld),
    }  # fmt: skip
    for name, verbs in commands.items():
        for group, command in zip((play_app, dump_app, list_app), verbs, strict=True):
            group.command(name)(command)


_add_env_commands()
