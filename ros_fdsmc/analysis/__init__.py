"""Numerical analysis of sampled series (numpy/scipy; never rclpy).

The analyses work on arrays; the two modules that take a recorded run (``run_data``,
``param_changes``) read it through :mod:`ros_fdsmc.bag` (lazily, inside their functions), so
the rest imports neither rosbags nor mcap.

Modules
-------
metrics
    :func:`~ros_fdsmc.analysis.metrics.rmse`, :func:`~ros_fdsmc.analysis.metrics.chattering_index`.
poincare
    :func:`~ros_fdsmc.analysis.poincare.poincare_section`.
embedding
    Delay embedding, lag (autocorrelation, mutual information), dimension (false neighbours).
rosenstein
    :func:`~ros_fdsmc.analysis.rosenstein.rosenstein`: largest Lyapunov exponent of a series.
benettin
    :func:`~ros_fdsmc.analysis.benettin.benettin`: largest Lyapunov exponent of a map.
spectrum, neighbours, reference_systems
    Power spectrum and mean period; Theiler-window neighbours; Lorenz, Hénon, logistic.

See docs/analysis.md for defaults and measured accuracy.
"""

__all__ = [
    "ablation",
    "adaptive",
    "adaptive_figure",
    "benettin",
    "bifurcation_diagram",
    "compare",
    "delay_lyapunov",
    "embedding",
    "figures",
    "lyapunov_figure",
    "metrics",
    "neighbours",
    "paper_report",
    "param_changes",
    "poincare",
    "reference_systems",
    "results_file",
    "results_tables",
    "robustness",
    "robustness_report",
    "rosenstein",
    "rosenstein_fit",
    "run_analysis",
    "run_data",
    "run_figures",
    "spectrum",
    "sync_metrics",
    "tangent",
    "tangent_kernels",
    "wall_timing",
]
