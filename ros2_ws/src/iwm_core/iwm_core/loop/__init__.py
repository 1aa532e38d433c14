"""The plant's 1 kHz loop without the middleware: what each step applies (``policy``), the
road samples it steps on (``road_buffer``) and how its timing is measured and judged
(``timing``). Pure, typed, no rclpy: the plant node drives these, ``score`` reads a bag
with the same definitions, and each is unit-tested on its own.
"""
