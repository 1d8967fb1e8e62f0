"""retime"""
