"""A whole run (``runner``): the step loop fed to recorders, each writing its files."""
