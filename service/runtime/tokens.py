"""The bearer tokens a server accepts: read from a setting's comma-separated list or from a file, one a line.

Errors name where the bad token is (its setting, or line of the file), never the token itself.
"""

from __future__ import annotations

import re
from pathlib import Path

# RFC 6750's b64token; '#' is none of its characters, so it can start a comment anywhere on a line of a file.
TOKEN = re.compile(r"[A-Za-z0-9\-._~+/]+=*")
MIN_LENGTH = 16
RULE = (
    f"a token is at least {MIN_LENGTH} characters: letters, digits, '-._~+/', then any '=' (e.g. openssl rand -hex 32)"
)


def checked(token: str, where: str) -> str:
    """`token`, or ValueError saying that the token `where` breaks the rule (without the token)."""
    if len(token) < MIN_LENGTH or not TOKEN.fullmatch(token):
        raise ValueError(f"{where}: {RULE}")
    return token


def listed_tokens(text: str) -> list[str]:
    """The tokens of a comma-separated list; ValueError for a bad one or for none (an empty value is an error,
    not authentication turned off: a variable set from an unset one must not open the service)."""
    items = [item.strip() for item in text.split(",")]
    tokens = [checked(t, f"token {i} of the list") for i, t in enumerate(items, 1) if t]
    if not tokens:
        raise ValueError("the list names no token (unset the setting to turn authentication off)")
    return tokens


def file_tokens(path: Path) -> list[str]:
    """The tokens of a file, one a line (blank lines ignored, '#' to the end of a line is a comment);
    ValueError naming the file for one that cannot be read, a bad token or none."""
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as error:
        raise ValueError(f"cannot read the tokens file {path}: {error.strerror or error}") from error
    except UnicodeDecodeError as error:
        raise ValueError(f"the tokens file {path} is not UTF-8 text") from error
    tokens = []
    for number, line in enumerate(lines, 1):
        token = line.split("#", 1)[0].strip()
        if token:
            tokens.append(checked(token, f"line {number} of the tokens file {path}"))
    if not tokens:
        raise ValueError(f"the tokens file {path} lists no token")
    return tokens
