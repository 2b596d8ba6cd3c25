"""Participant ids: pseudonyms, checked before anything is written.

An id is NFKC-normalised (a full-width ``Ｐ０１`` is ``P01``), at most :data:`MAX_LENGTH`
characters, and must match the protocol's ``participant_id_pattern`` in full. An id that looks
like a person's name or an e-mail address is allowed where the pattern allows it, with a warning:
a store of pseudonymous data should not hold names (docs/study.md, "Participant ids").
"""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Callable

from hitl_study.errors import UserInputError, echo

MAX_LENGTH = 64
_EMAIL = re.compile(r"[^@\s]+@[^@\s]+\.[A-Za-z]{2,}")
# Capitalised words, optionally joined by '_', '-', '.', or a space, and no digit: "Jane_Doe".
_NAME = re.compile(r"[A-Z][a-z]+(?:[ _.\-]?[A-Z][a-z]+){0,3}")


def personal_data_hint(participant: str) -> str | None:
    """Why ``participant`` looks like personal data (a name, an e-mail address), or None.

    Examples
    --------
    >>> personal_data_hint("P01") is None
    True
    >>> personal_data_hint("Jane_Doe")
    'looks like a name'
    >>> personal_data_hint("jane@lab.org")
    'looks like an e-mail address'
    """
    if _EMAIL.fullmatch(participant):
        return "looks like an e-mail address"
    if _NAME.fullmatch(participant):
        return "looks like a name"
    return None


def check_participant_id(
    participant: str, pattern: str, warn: Callable[[str], None] | None = None
) -> str:
    """The normalised participant id, or ``UserInputError`` naming what is wrong.

    Parameters
    ----------
    participant : str
        The id as given (``--participant``).
    pattern : str
        The protocol's ``participant_id_pattern`` (matched in full).
    warn : callable, optional
        Receives one line when the id looks like a name or an e-mail address.

    Returns
    -------
    str
        The NFKC-normalised id.
    """
    if len(participant) > 4 * MAX_LENGTH:  # before normalising: NFKC may lengthen a string
        raise UserInputError(f"participant id of {len(participant)} characters: at most "
                             f"{MAX_LENGTH}", key="--participant")
    normalised = unicodedata.normalize("NFKC", participant)
    if not normalised:
        raise UserInputError("participant id is empty", key="--participant")
    if len(normalised) > MAX_LENGTH:
        raise UserInputError(f"participant id {echo(normalised, 40)} has {len(normalised)} "
                             f"characters: at most {MAX_LENGTH}", key="--participant")
    if not re.fullmatch(pattern, normalised):
        raise UserInputError(
            f"participant id {echo(normalised)} does not match the protocol's "
            f"participant_id_pattern {echo(pattern, 80)}: use a pseudonym such as P01",
            key="--participant")
    hint = personal_data_hint(normalised)
    if hint is not None and warn is not None:
        warn(f"participant id {normalised!r} {hint}: use a pseudonym (such as P01)")
    return normalised
