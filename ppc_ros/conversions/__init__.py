"""Message ↔ array conversion: the only package that knows both ROS messages and arrays.

One module per message family (``time``, ``state``, ``reference``, ``wrench``, ``obstacles``,
``trajectory``, ``global_plan``, ``diagnostics``), ``live`` (the live view's topics), and
the ROS-free ones ``ppc_ros.bags`` reads recorded messages with: ``cdr`` (the one CDR reader,
both byte orders) and ``typestore`` (Jazzy's message definitions); ``ros_types`` imports
rclpy message classes by type name. Every function validates what it reads and raises
``ppc_ros.errors.InputError`` naming the field and the bad value.
"""
