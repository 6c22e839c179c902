"""Message ↔ array conversion: the only package that knows both ROS messages and arrays.

One module per message family (``time``, ``state``, ``wrench``, ``obstacles``,
``trajectory``, ``global_plan``, ``diagnostics``), and ``cdr``: the one CDR reader (both byte
orders, no ROS import; ``ppc_ros.bags`` reads recorded messages with it). Every function
validates what it reads and raises ``ppc_ros.errors.InputError`` naming the field and the bad
value.
"""
