"""The paper's studies, one module per figure or table, and the studies beyond it (severity,
noise).
"""
