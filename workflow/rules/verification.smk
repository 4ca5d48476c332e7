# verification rules (being written)


def verification_targets():
    return []
