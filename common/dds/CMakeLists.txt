cdhd_add_module(cdhd_dds DEPS cdhd_base fastrtps fastcdr cdhd_idl)
