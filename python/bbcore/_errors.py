"""The exception hierarchy of bbcore. The extension raises these classes."""


class BbError(Exception):
    """Base class of every error raised by bbcore."""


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
