"""Keep API keys out of everything harecap stores: pure functions over text.

A server's error body may echo the request's headers, and a user may paste a key where a name
belongs. :func:`redact` removes the key in use and anything shaped like a credential from text
kept from a server; :func:`looks_like_key` and :func:`credential_params` let the config refuse
keys given in the wrong place, without echoing them.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from urllib.parse import parse_qsl, urlsplit

REDACTED = "[REDACTED]"

_BEARER = re.compile(r"(?i)\b(bearer|basic|token)(\s+)[A-Za-z0-9._~+/=:-]{4,}")
_FIELD = re.compile(
    r"""(?ix)
    (["']?\b(?:authorization|proxy-authorization|x-api-key|api[-_]?key|access[-_]?token
            |secret|password|auth[-_]?token)\b["']?
     \s*[:=]\s*["']?)
    (?!\[REDACTED\]|(?:bearer|basic|token)\s)
    ([^\s"',&;}]+)
    """
)

_KEY_PREFIXES = (
    "sk-", "sk_", "hf_", "ghp_", "gho_", "ghu_", "ghs_", "ghr_", "github_pat_", "glpat-",
    "xoxb-", "xoxp-", "xoxa-", "AKIA", "ASIA", "AIza", "gsk_", "pplx-", "nvapi-", "r8_",
    "sess-", "key-",
)  # fmt: skip
"""How the keys of common hosted APIs and code hosts begin."""

_CREDENTIAL_PARAM = re.compile(r"(?i)(key|token|secret|password|passwd|auth|sig|signature)")


def redact_exact(text: str, secrets: Iterable[str]) -> str:
    """``text`` with each of ``secrets`` (of 4 characters or more) replaced; nothing else.

    For a model's reply, where credential-like words may be the model's own text.
    """
    for secret in secrets:
        if len(secret) >= 4:
            text = text.replace(secret, REDACTED)
    return text


def redact(text: str, secrets: Iterable[str] = ()) -> str:
    """``text`` with each of ``secrets`` and every credential-shaped part replaced.

    Credential-shaped: ``Bearer <token>`` (and ``Basic``/``Token``), and the value after
    ``Authorization``, ``api_key``, ``x-api-key``, ``access_token``, ``secret``, ``password``
    as a header (``:``), a parameter (``=``) or a JSON field.

    >>> redact('echo: {"Authorization": "Bearer sk-abc123456"} api_key=abcd1234&x=1')
    'echo: {"Authorization": "Bearer [REDACTED]"} api_key=[REDACTED]&x=1'
    >>> redact("the key was s3cr3t-value", ["s3cr3t-value"])
    'the key was [REDACTED]'
    """
    text = redact_exact(text, secrets)
    text = _BEARER.sub(lambda m: f"{m.group(1)}{m.group(2)}{REDACTED}", text)
    return _FIELD.sub(lambda m: f"{m.group(1)}{REDACTED}", text)


def looks_like_key(value: str) -> bool:
    """Whether ``value``, given as the *name* of a variable, is more likely a key itself.

    True for the prefixes of common API keys (``sk-``, ``hf_``, ``ghp_``, ...) and for long
    mixed-case names with digits, which no one gives a variable.

    >>> looks_like_key("OPENAI_API_KEY"), looks_like_key("hf_AbCdEfGhIjKlMnOpQrStUv12")
    (False, True)
    >>> looks_like_key("my_key"), looks_like_key("Ab3dEf6hIj9lMn2pQr5tUv8x")
    (False, True)
    """
    if value.startswith(_KEY_PREFIXES):
        return True
    mixed = any(c.islower() for c in value) and any(c.isupper() for c in value)
    return len(value) >= 20 and mixed and sum(c.isdigit() for c in value) >= 2


def credential_params(url: str) -> list[str]:
    """The names of query parameters of ``url`` that look like they carry a credential.

    >>> credential_params("https://h/v1?api-version=2024-06-01&api_key=x")
    ['api_key']
    """
    query = urlsplit(url).query
    return [
        name
        for name, _ in parse_qsl(query, keep_blank_values=True)
        if _CREDENTIAL_PARAM.search(name)
    ]
