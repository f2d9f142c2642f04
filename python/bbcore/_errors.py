"""The exception hierarchy of bbcore. The extension raises these classes."""


class BbError(Exception):
    """Base class of every error raised by bbcore.

    Besides the message, an error carries what it is about, as attributes (``None`` where
    they do not apply): ``path`` (the field path such as ``"effect.0.a1"``, or the file),
    ``value`` (the offending value, a float when it is a number), ``t`` (the time of an
    integration failure, s), ``line`` and ``column`` (of a log or manifest) and ``message``
    (the text without the location).
    """

    path: "str | None" = None
    value: "float | str | None" = None
    t: "float | None" = None
    line: "int | None" = None
    column: "str | None" = None
    message: "str | None" = None


class ScenarioError(BbError, ValueError):
    """A scenario is malformed or out of range; the message names the field path."""


class DataError(BbError, ValueError):
    """A measured log or its manifest is unusable; the message names file, line and column."""


class IntegrationError(BbError):
    """The simulation could not be continued (the ball left the beam, chattering, ...)."""


class AnalysisError(BbError):
    """A design or an analysis could not be carried out."""


for _cls in (BbError, ScenarioError, DataError, IntegrationError, AnalysisError):
    _cls.__module__ = "bbcore"
