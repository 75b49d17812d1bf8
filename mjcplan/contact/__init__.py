"""Contact: the crust model and the statics it feeds (paper Sec. IV.A, eq. 2; docs/design.md §3-§6).

- :mod:`~mjcplan.contact.compliance`: the crust's thickness at a TCP from the mobile base's compliance;
- :mod:`~mjcplan.contact.crust`: ``free`` / ``contact`` / ``collision`` of an object pose and its contact set;
- :mod:`~mjcplan.contact.contacts`: the contact set (points, normals, signed distances, geoms);
- :mod:`~mjcplan.contact.statics`: the force QP, the least hand force that balances the object;
- :mod:`~mjcplan.contact.grasp_wrench`: what the parallel grip's two pads can transmit;
- :mod:`~mjcplan.contact.qp`: the QP backends (daqp, its retry, proxqp, any qpsolvers backend).
"""
