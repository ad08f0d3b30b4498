"""`harecap env`: play, dump and list environments.

The group has one sub-group per verb (``play``, ``dump``, ``list``); each environment adds its
own command to them, so ``harecap env dump robotouille ...`` and ``harecap env dump alfworld ...``
take the options that fit their env.
"""

import typer

from harecap.cli import env_alfworld, env_robotouille

app = typer.Typer(
    no_args_is_help=True,
    help="Play, dump and list environments.",
    epilog="Example: harecap env play robotouille --task synchronous/0_cheese_sandwich --seed 42",
)
play_app = typer.Typer(
    no_args_is_help=True,
    help="Play an environment yourself, at a prompt.",
    epilog="Example: harecap env play robotouille --task synchronous/0_cheese_sandwich --seed 42",
)
dump_app = typer.Typer(
    no_args_is_help=True,
    help="Print an episode as one JSON object (conformance output).",
    epilog="Example: harecap env dump robotouille --task synchronous/0_cheese_sandwich --seed 42",
)
list_app = typer.Typer(
    no_args_is_help=True,
    help="List the tasks or games of a split.",
    epilog="Example: harecap env list robotouille --split synchronous",
)
app.add_typer(play_app, name="play")
app.add_typer(dump_app, name="dump")
app.add_typer(list_app, name="list")

env_robotouille.register(play=play_app, dump=dump_app, list_=list_app)
env_alfworld.register(play=play_app, dump=dump_app, list_=list_app)
