"""osor_config: finding and reading the YAML files in ``config/`` with errors that name the key."""

from .loader import CONFIG_DIR_ENV, ConfigError, ConfigNode, config_dir, load_config, read_config

__all__ = ["CONFIG_DIR_ENV", "ConfigError", "ConfigNode", "config_dir", "load_config", "read_config"]
