"""Issue 37: do the exact CPU savings change what SAC and SAC-Reg learn? (plan.yaml, run.py, analyse.py)"""
