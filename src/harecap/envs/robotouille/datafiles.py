"""Where the upstream Robotouille files live, and which files (with their sha256) we pin.

The data folder is laid out like an upstream checkout: ``domain/robotouille.json`` and
``environments/env_generator/examples/<split>/<task>.json``. It is found through
``--data-dir``, ``$HARECAP_DATA_DIR`` (the folder itself or a folder holding ``robotouille/``)
or the user cache (``~/.cache/harecap/robotouille``); ``harecap data fetch robotouille`` fills
the cache.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from harecap.envs.datadir import resolve_data_dir
from harecap.errors import DataNotFoundError

COMMIT = "c8236a2e3afa75354475ade9147dc38a7e589944"
"""The pinned upstream commit (portal-cornell/robotouille, branch ``release``)."""

REPOSITORY = "portal-cornell/robotouille"

DEFAULT_BASE_URL = f"https://raw.githubusercontent.com/{REPOSITORY}/{COMMIT}"
"""Raw file URLs are ``<base>/<path>``."""

BASE_URL_ENV = "HARECAP_ROBOTOUILLE_BASE_URL"
"""Overrides :data:`DEFAULT_BASE_URL` (a mirror, or a local server in tests)."""

DATA_DIR_ENV = "HARECAP_DATA_DIR"

DOMAIN_FILE = "domain/robotouille.json"
EXAMPLES_DIR = "environments/env_generator/examples"

FETCH_HINT = "run `harecap data fetch robotouille` to download the pinned upstream files"

_EX = EXAMPLES_DIR
FILES: Mapping[str, str] = {
    "LICENSE": "5f51958a4a23931ef0a34c55b02aca9701eceb7ebe71948ec7c146119206c0dc",
    DOMAIN_FILE: "5641afb0960b5a637ef7d4e28d4aae36767ce3357c2807d1eca9e13f16722f76",
    f"{_EX}/asynchronous/0_cheese_chicken_sandwich.json":
        "a2096bdc1820a6d095daa254e0db2ec00801b6fcf0db63f15f62a47dfa9be4d5",
    f"{_EX}/asynchronous/1_lettuce_chicken_sandwich.json":
        "5bd7821c9c4d38c7d4962eab9997d98b842e223e67e208d06fd3f30c49f40ea6",
    f"{_EX}/asynchronous/2_lettuce_tomato_fried_chicken_sandwich.json":
        "79ed108e56e6ff6773ac8c704b2474f4c0ecd0a65eb6956d81c48c95e604dcb1",
    f"{_EX}/asynchronous/3.1_lettuce_cheeseburger.json":
        "5b6c62108e7c6d8941b58049a66a0098ea8885714c9dd8f080c2ebf8cc835312",
    f"{_EX}/asynchronous/3_tomato_burger_and_fries.json":
        "92c380a34ad31e323f2470fe8016c376fa989fb8b5c0383db969960eec9f36fb",
    f"{_EX}/asynchronous/4_onion_cheese_burger_and_fried_onion.json":
        "8ffc1040814ca654e80678699df0ac93a44974ba378e812fb2eeee37f26ddb98",
    f"{_EX}/asynchronous/5_potato_soup.json":
        "4386f0a9c2f7a446145f3585585482aa8a364f6dc9757bcb4c3ad4c25efbfb64",
    f"{_EX}/asynchronous/6_onion_soup.json":
        "5c9bbe5e7226540bea3a82117f59d55815566ae7043d6371e27e230125865c02",
    f"{_EX}/asynchronous/7_tomato_soup_and_lettuce_chicken_sandwich.json":
        "4a94953edd93e6c59f8099a9e366e2c9aa07a457eb0850011dc9fc6e0cb03914",
    f"{_EX}/asynchronous/8_onion_tomato_soup_and_two_chicken_sandwich.json":
        "ba51f62c844a823f4b160d2df4d404bf2d8bd6161e4f88ef7ca20c1967d9e099",
    f"{_EX}/asynchronous/9_onion_potato_soup_and_fried_onion_ring_lettuce_burger_and_onion_"
    "cheese_sandwich.json":
        "6f02046ffba997f0353a8379529acf19d94618823e357d544cefb57635b8f66d",
    f"{_EX}/asynchronous_train/0_chicken_onion_sandwich.json":
        "ca00a2b4e85bb4a06724c604758b658b7d051a7c8f1343d6419a0de8ee54ba21",
    f"{_EX}/synchronous/0_cheese_sandwich.json":
        "0740bf55cd407f050ba8cb37ae02d41ed17e76e40ba2c32e69afd6d392262dbf",
    f"{_EX}/synchronous/1_lettuce_sandwich.json":
        "9c25a9de139a01b7f561e82777fa07e4dda2b6789a4e3de23e72e49e10076b4b",
    f"{_EX}/synchronous/2_lettuce_tomato_sandwich.json":
        "c8b10780bf7c157d0b69734ba3b56d8b0f76717e5e80156099d44d4a3f04fe91",
    f"{_EX}/synchronous/3_burger.json":
        "1558b9ce9c8eec0024c597d03bf8b30c9dd22d722e52772de8ab33a5186cd53a",
    f"{_EX}/synchronous/4_cheeseburger.json":
        "258e0d15ace0c1462444e12100e3a0790496063063a81a1fa0d16e765a00bc77",
    f"{_EX}/synchronous/5_double_cheeseburger.json":
        "04523fbb62264636c4a133804edde53b08068da273df3bba4e55e1ba7934f9e8",
    f"{_EX}/synchronous/6_lettuce_tomato_cheeseburger.json":
        "58bbbaa99bf687f37df6663eb9e78698daf8a8a502915bc5455bfcac0bbdf198",
    f"{_EX}/synchronous/7_two_lettuce_chicken_sandwich.json":
        "dcc395041198366613dffffb2d454d170ce9ff73ac7dac4d586caf6a197575cc",
    f"{_EX}/synchronous/8_two_lettuce_tomato_burger.json":
        "da9a2e4eeac124e54a280ccd1fe73d6afe93ad6b6d323ff0379cc3f190160b1c",
    f"{_EX}/synchronous/9_onion_cheese_burger_and_lettuce_tomato_chicken_sandwich.json":
        "ce748bdcd2f9e5ea7ae1345b3e4f4d0d8a2012b03093e55669d7b3a700822812",
    f"{_EX}/synchronous_train/0_cheese_onion_sandwich.json":
        "d8dbb61078b9bfd2b1b6219c6411aa34ed8496d818b8139c46563e35b69d7de1",
}  # fmt: skip
"""Every pinned file (path relative to the repository root) and its sha256."""


def resolve_robotouille_dir(explicit: Path | None = None) -> Path:
    """The Robotouille data folder: ``explicit``, ``$HARECAP_DATA_DIR`` or the user cache.

    Raises:
        DataNotFoundError: none holds ``domain/robotouille.json``; the message names both fixes.
    """
    return resolve_data_dir(
        "robotouille",
        explicit,
        env_vars=(DATA_DIR_ENV,),
        marker=DOMAIN_FILE,
        fetch_hint=FETCH_HINT,
    )


def domain_path(root: Path) -> Path:
    """The domain file inside a data folder."""
    return root / DOMAIN_FILE


def task_path(root: Path, task_name: str) -> Path:
    """The environment file of ``task_name`` (``synchronous/0_cheese_sandwich``).

    Raises:
        DataNotFoundError: the file is not there.
    """
    path = root / EXAMPLES_DIR / f"{task_name}.json"
    if not path.is_file():
        raise DataNotFoundError(
            f"no Robotouille task {task_name!r}: {path} does not exist (task names look like "
            f"'synchronous/0_cheese_sandwich'); if the data folder is incomplete, {FETCH_HINT}"
        )
    return path
