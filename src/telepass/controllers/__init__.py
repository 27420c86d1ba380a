"""The bilateral controller types, one module each (`position_force`, `position_position`,
`position_position_reflected`, `four_channel`, `gain_matrix`, `state_space`), each declaring a
`kind.ControllerType`; `registry` finds them by name and `gains` gives any controller's gains
as arrays. `lawrence` is the four-channel two-port in closed form.

Nothing is imported here: the type modules import `kind`, and the registry imports them.
"""
