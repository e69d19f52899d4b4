motion: hold
