"""The default configuration of the OSOR hand software, installed as the package ``osor_config.defaults``.

``osor config export DIR`` writes a copy to edit; ``osor --config-dir DIR`` (or ``OSOR_CONFIG_DIR``)
uses it instead of these.
"""
