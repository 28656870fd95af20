"""The spacecraft application: Liu et al. 2022's spacecraft with a hoop-truss antenna.

Built on the generic master (:mod:`cosim`) and the physics (:mod:`components`):
the component catalogue (:mod:`hooptruss.catalog`, registered by
:mod:`hooptruss.plugin`), the paper's system (:mod:`hooptruss.paper`), the
monolithic reference (:mod:`hooptruss.reference`), the finite-difference
thermal reference (:mod:`hooptruss.thermal_fd`), the Rerun 3D truss view
(:mod:`hooptruss.truss_view`), ``cosim modal`` and ``cosim reproduce``.
"""
