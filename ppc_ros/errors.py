"""The package's exception tree; every message names the bad input and its value."""


class PpcError(Exception):
    """Base of every error ppc_ros raises on purpose."""


class ConfigError(PpcError, ValueError):
    """A setting, parameter or scenario value is missing, unknown or out of range."""


def check_known_keys(label: str, values, known) -> None:
    """Raise ConfigError naming ``label`` when ``values`` has keys outside ``known``."""
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ConfigError(f'{label}: unknown key(s) {", ".join(unknown)}; known: '
                          f'{", ".join(sorted(known))}')


class InputError(PpcError, ValueError):
    """A runtime input (command, message, array) is malformed: wrong shape, NaN, wrong frame."""


class BagError(PpcError):
    """A bag directory or MCAP file is missing, truncated, corrupt or empty."""
