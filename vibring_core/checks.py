class Check: pass
def design_checks(): pass
