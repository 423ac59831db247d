"""osor_cli: the ``osor`` command (``osor up``, ``osor sim``, ``osor info``)."""
