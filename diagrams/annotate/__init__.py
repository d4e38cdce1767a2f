"""A person's demonstrations in a browser: the server, its page and the shared annotation logic."""
