"""Parsing shared by the commands' options: a comma-separated list of names."""

from __future__ import annotations

from harness.errors import HarnessUsageError


def comma_list(text: str, flag: str | None = None) -> list[str]:
    """The items of the comma-separated ``text``, each stripped, empty ones dropped
    (``" a, ,b "`` -> ``["a", "b"]``).

    With ``flag`` (the option's name, e.g. ``"--variants"``) an empty result is the one-line
    :class:`HarnessUsageError` ``"<flag> is empty"``; without it, an empty list.
    """
    items = [item.strip() for item in text.split(",") if item.strip()]
    if not items and flag is not None:
        raise HarnessUsageError(f"{flag} is empty")
    return items
