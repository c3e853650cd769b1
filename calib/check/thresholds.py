"""placeholder"""
def add_threshold_options(parser):
    pass
